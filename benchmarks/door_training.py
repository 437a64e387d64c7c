"""Door training throughput: env steps/s of door presets (rollout + GAE + PPO epochs) at several
depth resolutions and env counts, beside the bare env with and without auto-reset.

One JSON line per measurement, all from one process so that they compare: `kind` is `bare`
(`jit(vmap(step))` in a scan of `--num-steps` steps with random commands; `reset` says which
auto-reset: none, every step, or a prepared start refreshed once per rollout as the learners
do) or `train` (the preset's compiled update, vmapped over `--num-seeds`, with `--envs` and the
depth changed; the rest of the preset as it is). `compile_s` includes the first call.

    python benchmarks/door_training.py --depths 0 16 64 --envs 256 4096
    JAX_PLATFORMS=cpu python benchmarks/door_training.py --depths 16 --envs 4 --num-steps 4 \
        --presets door-ppo --min-seconds 1 --network-scale 0.03125
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

import jax
from train_throughput import measure

from hrl4in_jax import xla_flags
from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs import AutoReset, registry
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.presets import PRESETS

RESETS = ("none", "every step", "cached")


def door_options(preset: str, depth: int, args) -> DoorConfig:
    """The preset's door options with the depth resolution (0: off) and solver settings."""
    return dataclasses.replace(
        PRESETS[preset].config.env.door,
        depth_resolution=depth or None,
        solver_iterations=args.solver_iterations,
        line_search_iterations=args.line_search_iterations,
    )


def door_config(preset: str, depth: int, num_envs: int, args) -> TrainConfig:
    """The preset with another env count (each level's minibatches cut to a divisor of it),
    `door_options` and, for CPU smoke runs, networks scaled by `--network-scale`."""
    base = PRESETS[preset].config
    fit = lambda ppo: dataclasses.replace(
        ppo, num_minibatches=math.gcd(num_envs, ppo.num_minibatches)
    )
    door = door_options(preset, depth, args)
    network = base.network
    if args.network_scale != 1.0:
        scaled = lambda n: max(1, int(n * args.network_scale))
        network = dataclasses.replace(
            network, hidden_size=scaled(network.hidden_size), gru_size=scaled(network.gru_size)
        )
    return dataclasses.replace(
        base,
        env=dataclasses.replace(base.env, door=door),
        network=network,
        ppo=fit(base.ppo),
        hrl=dataclasses.replace(base.hrl, hl=fit(base.hrl.hl)),
        num_envs=num_envs,
        num_steps=args.num_steps,
        num_seeds=args.num_seeds,
        total_env_steps=num_envs * args.num_steps * 1000,
    )


def bare(depth: int, num_envs: int, reset: str, args) -> dict:
    """Env steps/s of the door env alone under random commands, with the given auto-reset."""
    env = registry.make("door", door_options("door-ppo", depth, args))
    if reset != "none":
        env = AutoReset(env, cached=reset == "cached")
    step = jax.vmap(env.step)

    def rollout(state, key):
        if reset == "cached":
            state = jax.vmap(env.refresh)(state)

        def body(s, k):
            action = jax.random.uniform(k, (num_envs, 7), minval=-1.0, maxval=1.0)
            return step(s, action), None

        state, _ = jax.lax.scan(body, state, jax.random.split(key, args.num_steps))
        return state

    run = registry.jit("door", rollout, donate_argnums=0)
    keys = jax.random.split(jax.random.PRNGKey(0), num_envs)
    state = jax.block_until_ready(registry.jit("door", jax.vmap(env.reset))(keys))
    t0 = time.perf_counter()
    state = jax.block_until_ready(run(state, jax.random.PRNGKey(1)))
    compile_s = time.perf_counter() - t0
    calls, t0 = 0, time.perf_counter()
    while True:
        state = jax.block_until_ready(run(state, jax.random.PRNGKey(2 + calls)))
        calls += 1
        if (elapsed := time.perf_counter() - t0) >= args.min_seconds:
            break
    rate = calls * num_envs * args.num_steps / elapsed
    return {"env_steps_per_s": round(rate, 1), "compile_s": round(compile_s, 2)}


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", nargs="+", default=["door-ppo", "door-hrl4in"])
    parser.add_argument("--depths", type=int, nargs="+", default=[0, 16, 64], help="0 = off")
    parser.add_argument("--envs", type=int, nargs="+", default=[256, 4096])
    parser.add_argument("--num-steps", type=int, default=128)
    parser.add_argument("--num-seeds", type=int, default=1)
    parser.add_argument("--min-seconds", type=float, default=5.0)
    parser.add_argument("--network-scale", type=float, default=1.0, help="for CPU smoke runs")
    parser.add_argument("--no-bare", action="store_true", help="skip the bare-env lines")
    parser.add_argument("--solver-iterations", type=int, help="default: the model's (3)")
    parser.add_argument("--line-search-iterations", type=int, help="default: the model's (8)")
    args = parser.parse_args()
    device = {"device": jax.devices()[0].device_kind, "jax_version": jax.__version__}
    opt = registry.make("door", door_options("door-ppo", 0, args)).unwrapped.model.opt
    solver = [int(opt.iterations), int(opt.ls_iterations)]  # solver / line search
    for depth in args.depths:
        for num_envs in args.envs:
            common = dict(device, depth=depth, num_envs=num_envs, num_steps=args.num_steps)
            common["solver_iterations"] = solver
            if not args.no_bare:
                for reset in RESETS:
                    line = dict(
                        common, kind="bare", reset=reset, **bare(depth, num_envs, reset, args)
                    )
                    print(json.dumps(line), flush=True)
            for preset in args.presets:
                config = door_config(preset, depth, num_envs, args)
                result = measure(config, 1, args.min_seconds, devices=1, layout="envs")
                rate = result["env_steps_per_s"]
                line = dict(
                    common,
                    kind="train",
                    preset=preset,
                    seeds=args.num_seeds,
                    gru=config.network.gru_size,
                    minibatches=config.ppo.num_minibatches,
                    env_steps_per_s=round(rate, 1),
                    compile_s=round(result["compile_s"], 2),
                    temp_gib=result["temp_gib"],
                )
                print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
