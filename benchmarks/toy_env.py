"""ToyEnv throughput: `jit(scan(vmap(step)))` with random actions and auto-reset.

Prints one JSON line per batch size (device, jax_version, batch, steps, env_steps_per_s,
compile_s, ...). Actions come from an integer hash of (step, env index), a handful of int ops
per env, so the measurement is the env and not the action sampler. The carried state is
donated, so huge batches do not need two copies of it.

    JAX_PLATFORMS=cpu python benchmarks/toy_env.py --min-log2 0 --max-log2 20 --steps 100
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp

from hrl4in_jax import xla_flags
from hrl4in_jax.envs import AutoReset, EpisodeStats
from hrl4in_jax.envs.toy import ToyEnv


def hashed_actions(step: jax.Array, batch: int) -> jax.Array:
    """Pseudo-random [base, arm] per env from a 32-bit mix of (step, env index).  # [batch, 2]"""
    h = jnp.arange(batch, dtype=jnp.uint32) * jnp.uint32(0x9E3779B1)
    h = h ^ (step.astype(jnp.uint32) * jnp.uint32(0x85EBCA77))
    h = (h ^ (h >> 15)) * jnp.uint32(0x2C1B3C6D)
    h = h ^ (h >> 12)
    base = h >> 30  # top 2 bits: uniform over 4
    arm = (((h >> 8) & 0xFFFF) * 3) >> 16  # 16 bits scaled to [0, 3)
    return jnp.stack([base, arm], axis=-1).astype(jnp.int32)


def make_rollout(env, batch: int, steps: int, unroll: int = 1):
    """`rollout(state, first_step) -> state`: `steps` batched steps in one compiled scan."""
    step = jax.vmap(env.step)

    def body(state, t):
        return step(state, hashed_actions(t, batch)), None

    def rollout(state, first_step):
        ts = first_step + jnp.arange(steps, dtype=jnp.int32)
        return jax.lax.scan(body, state, ts, unroll=unroll)[0]

    return jax.jit(rollout, donate_argnums=0)


def measure(env, batch: int, steps: int, unroll: int, min_seconds: float, seed: int) -> dict:
    keys = jax.random.split(jax.random.PRNGKey(seed), batch)  # raw uint32 keys  # [batch, 2]
    # Copies, so that no two leaves share a buffer (final_obs is obs after a reset) when donated.
    state = jax.tree.map(jnp.copy, jax.vmap(env.reset)(keys))
    rollout = make_rollout(env, batch, steps, unroll)
    first = jnp.int32(0)

    start = time.perf_counter()
    compiled = rollout.lower(state, first).compile()
    compile_s = time.perf_counter() - start

    state = jax.block_until_ready(compiled(state, first))  # warm-up
    reps, elapsed = 0, 0.0
    while elapsed < min_seconds or reps == 0:
        start = time.perf_counter()
        state = jax.block_until_ready(compiled(state, jnp.int32((reps + 1) * steps)))
        elapsed += time.perf_counter() - start
        reps += 1
    return {
        "batch": batch,
        "steps": steps,
        "unroll": unroll,
        "reps": reps,
        "seconds": round(elapsed, 4),
        "env_steps_per_s": batch * steps * reps / elapsed,
        "compile_s": round(compile_s, 3),
    }


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-log2", type=int, default=0, help="smallest batch is 2**min_log2")
    parser.add_argument("--max-log2", type=int, default=20, help="largest batch is 2**max_log2")
    parser.add_argument("--steps", type=int, default=100, help="env steps per compiled scan")
    parser.add_argument("--unroll", type=int, default=1, help="scan steps fused per iteration")
    parser.add_argument("--min-seconds", type=float, default=1.0, help="timed time per point")
    parser.add_argument("--episode-stats", action="store_true", help="also wrap EpisodeStats")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if not 0 <= args.min_log2 <= args.max_log2:
        raise ValueError(
            f"--min-log2/--max-log2: expected 0 <= min <= max, got {args.min_log2}, {args.max_log2}"
        )
    if args.steps < 1 or args.unroll < 1:
        raise ValueError(
            f"--steps/--unroll: expected positive integers, got {args.steps}, {args.unroll}"
        )

    env = AutoReset(ToyEnv())
    if args.episode_stats:
        env = EpisodeStats(env)
    device = jax.devices()[0]
    for log2 in range(args.min_log2, args.max_log2 + 1):
        point = measure(env, 2**log2, args.steps, args.unroll, args.min_seconds, args.seed)
        record = {
            "device": device.device_kind,
            "platform": device.platform,
            "jax_version": jax.__version__,
            "wrappers": "EpisodeStats(AutoReset)" if args.episode_stats else "AutoReset",
            **point,
        }
        print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
