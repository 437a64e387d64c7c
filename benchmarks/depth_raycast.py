"""Door-env depth images/s and XLA's FLOP and byte counts: the fused caster against `mjx.ray`.

Each measurement renders `--batch` depth images at the start states (4 yaws repeated) inside one
`jit(vmap(...))`; compile excluded, best of `--repeats`. FLOPs and bytes are XLA's cost analysis
of that program, per image. Prints one JSON line per (caster, resolution).

    python benchmarks/depth_raycast.py --resolutions 16 64 --batch 256
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
from mujoco import mjx

from hrl4in_jax import xla_flags
from hrl4in_jax.envs.door import DoorEnv, observations
from hrl4in_jax.envs.door import constants as C

GROUP = tuple(int(g == C.STATIC_GEOM_GROUP) for g in range(6))


def casters(env: DoorEnv, resolution: int) -> dict:
    """Name -> (mjx.Data -> depth distances) for one env, both casters on the same rays."""
    ids, m, rays = env.ids, env.mjx_model, env._rays

    def general(d):
        origin = d.cam_xpos[ids.camera]
        dirs = rays @ d.cam_xmat[ids.camera].T
        return jax.vmap(lambda v: mjx.ray(m, d, origin, v, geomgroup=GROUP))(dirs)[0]

    def fused(d):
        return observations.depth_image(env._scene, d, ids, rays, resolution)

    return {"mjx.ray": general, "fused": fused}


def measure(batch: int, resolution: int, repeats: int) -> list[dict]:
    env = DoorEnv(depth_resolution=resolution)
    yaws = jnp.tile(jnp.linspace(-3.0, 3.0, 4), batch // 4 + 1)[:batch]
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    data = jax.jit(jax.vmap(env.reset_to))(yaws, keys).env_state.data
    records = []
    for name, cast in casters(env, resolution).items():
        compiled = jax.jit(jax.vmap(cast)).lower(data).compile()
        cost = compiled.cost_analysis()
        cost = cost[0] if isinstance(cost, list) else cost
        jax.block_until_ready(compiled(data))
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            jax.block_until_ready(compiled(data))
            best = min(best, time.perf_counter() - start)
        records.append(
            {
                "device": str(jax.devices()[0].device_kind),
                "jax_version": jax.__version__,
                "caster": name,
                "resolution": resolution,
                "batch": batch,
                "images_per_s": batch / best,
                "flops_per_image": cost.get("flops", 0.0) / batch,
                "bytes_per_image": cost.get("bytes accessed", 0.0) / batch,
            }
        )
    return records


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for resolution in args.resolutions:
        for record in measure(args.batch, resolution, args.repeats):
            print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
