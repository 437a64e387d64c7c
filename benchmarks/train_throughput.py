"""Full training throughput on the ToyEnv (flat PPO or HRL4IN): env steps/s of rollout + GAE +
PPO update.

One JSON line per (gru, num_envs) point: device, jax_version, num_envs, num_steps, gru, seeds,
epochs, minibatches, env_steps_per_s, compile_s, and the network's FLOPs per env step (forward
in the rollout, plus the bootstrap forward on the final observation, plus forward + backward ≈
3 forwards per epoch in the update) → achieved FLOP/s (and the fraction of `--peak-tflops`).
HRL4IN (`--algo hrl4in`, toy-hrl4in's settings with GRU/envs/steps from the flags) counts both
levels as if the HL were replayed at every step, plus its value of the final observation: the
nominal work (its replays skip the HL's held steps and add the LL's chunk lead-ins, see
`hrl4in_jax.nn.gru_scan`), so `achieved_tflops` is the rate of that nominal work.
Seeds are vmapped in one program, as the trainer runs them. `--devices D` splits the batch over a
mesh of D devices as the trainer does (`--layout envs`: each seed's env batch; `seeds`: whole
seeds); `--envs` is then the global env count per seed.

    JAX_PLATFORMS=cpu python benchmarks/train_throughput.py --envs 64 256 --gru 128 512
    python benchmarks/train_throughput.py --envs 1024 4096 16384 --peak-tflops 989
    JAX_PLATFORMS=cpu python benchmarks/train_throughput.py --reference  # the authors' toy shape
    JAX_PLATFORMS=cpu python benchmarks/train_throughput.py --reference --algo hrl4in
    XLA_FLAGS=--xla_force_host_platform_device_count=4 JAX_PLATFORMS=cpu \
        python benchmarks/train_throughput.py --gru 128 --envs 256 --devices 1 2 4
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import jax
import jax.numpy as jnp

from hrl4in_jax import xla_flags
from hrl4in_jax.config import EnvConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs import registry
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.api import run_updates
from hrl4in_jax.learners.env_factory import make_env, make_network
from hrl4in_jax.learners.registry import make_learner
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.rl import options
from hrl4in_jax.rl.hrl_agent import ll_observation
from hrl4in_jax.run.placement import make_placement
from hrl4in_jax.run.runner import SeedChunks


def forward_flops_per_env(model, obs: dict) -> float:
    """XLA's FLOP count of one actor-critic step for one env (no loops, so it is exact)."""
    hidden, reset = model.initial_hidden(1), jnp.ones((1,), bool)
    params = model.init(jax.random.PRNGKey(0), hidden, obs, reset)
    cost = jax.jit(model.apply).lower(params, hidden, obs, reset).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return float(cost["flops"])


def flops_per_env_step(config: TrainConfig) -> float:
    env = make_env(config.env)
    obs = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 1)).obs
    update = 3 * config.ppo.update_epochs  # forward + backward per epoch
    bootstrap = 0 if config.env.timeout_terminal else 1  # the critic on the final observation
    if config.algo == "ppo":
        forward = forward_flops_per_env(make_network(env.action_spec, config.network), obs)
        return forward * (1 + bootstrap + update)
    setup = hrl4in.make_setup(config)
    space = setup.space
    extra = options.ll_inputs(space, options.no_options(1, space.dim), obs)
    hl = forward_flops_per_env(setup.hl_model, obs)
    ll = forward_flops_per_env(setup.ll_model, ll_observation(obs, extra))
    return hl * (1 + bootstrap + 3 * config.hrl.hl.update_epochs) + ll * (1 + update)


def bench_config(algo: str, gru: int, num_envs: int, args) -> TrainConfig:
    """Flat PPO from the flags; HRL4IN from toy-hrl4in with the flags' sizes and SGD shape."""
    size = dict(num_envs=num_envs, num_steps=args.num_steps, num_seeds=args.num_seeds)
    size["total_env_steps"] = num_envs * args.num_steps * 1000
    sgd = dict(update_epochs=args.epochs, num_minibatches=args.minibatches)
    network = dict(gru_size=gru, gru_unroll=args.gru_unroll)
    if algo == "ppo":
        return TrainConfig(
            env=EnvConfig(), network=NetworkConfig(**network), ppo=PPOConfig(**sgd), **size
        )
    base = PRESETS["toy-hrl4in"].config
    return dataclasses.replace(
        base,
        network=dataclasses.replace(base.network, **network),
        ppo=dataclasses.replace(base.ppo, **sgd),
        hrl=dataclasses.replace(base.hrl, hl=dataclasses.replace(base.hrl.hl, **sgd)),
        **size,
    )


def measure(
    config: TrainConfig,
    updates_per_call: int,
    min_seconds: float,
    devices: int,
    layout: str,
    compile_only: bool = False,
) -> dict:
    learner = make_learner(config)
    placement = make_placement(devices, layout)
    placement.check(config)
    keys = jax.random.split(jax.random.PRNGKey(config.seed), config.num_seeds)
    seeds = config.num_seeds
    t0 = time.perf_counter()
    xla_options = registry.compiler_options(config.env.name)  # as the trainer compiles
    states = jax.block_until_ready(SeedChunks(learner, placement, None, xla_options).init(keys))
    shardings = jax.tree.map(lambda x: x.sharding, states)
    chunk = registry.jit(
        config.env.name,
        jax.vmap(lambda s: run_updates(learner, s, updates_per_call)[0]),
        donate_argnums=0,
        in_shardings=(shardings,),
        out_shardings=shardings,
    )
    compiled = chunk.lower(states).compile()
    compile_s = time.perf_counter() - t0
    memory = compiled.memory_analysis()  # XLA's buffer assignment for this device
    temp_gib = None if memory is None else round(memory.temp_size_in_bytes / 2**30, 2)
    rate, calls = None, 0
    if not compile_only:
        states = jax.block_until_ready(compiled(states))  # warm-up call
        t0 = time.perf_counter()
        while True:
            states = compiled(states)
            calls += 1
            jax.block_until_ready(states)
            elapsed = time.perf_counter() - t0
            if elapsed >= min_seconds:
                break
        rate = calls * updates_per_call * seeds * config.num_envs * config.num_steps / elapsed
    return {
        "env_steps_per_s": rate,
        "compile_s": compile_s,
        "timed_calls": calls,
        "temp_gib": temp_gib,
    }


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", choices=("ppo", "hrl4in"), default="ppo")
    parser.add_argument("--envs", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--gru", type=int, nargs="+", default=[128, 512])
    parser.add_argument("--num-steps", type=int, default=256)
    parser.add_argument("--num-seeds", type=int, default=1)
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--minibatches", type=int, default=8)
    parser.add_argument("--gru-unroll", type=int, default=1, help="GRU time steps per scan step")
    parser.add_argument("--updates-per-call", type=int, default=2)
    parser.add_argument("--min-seconds", type=float, default=5.0)
    parser.add_argument(
        "--peak-tflops",
        type=float,
        default=None,
        help="the device's peak TFLOP/s, to report the fraction of it reached",
    )
    parser.add_argument("--devices", type=int, nargs="+", default=[1], help="mesh sizes to run")
    parser.add_argument("--layout", choices=("envs", "seeds"), default="envs")
    parser.add_argument(
        "--compile-only",
        action="store_true",
        help="compile and report XLA's temp memory per call (temp_gib), without timing",
    )
    parser.add_argument(
        "--reference",
        action="store_true",
        help="the authors' toy configuration: 32 envs × 1024 steps, GRU 512, 4 × 32 minibatches",
    )
    args = parser.parse_args()
    if args.reference:
        args.envs, args.gru, args.num_steps = [32], [512], 1024
        args.epochs, args.minibatches, args.updates_per_call = 4, 32, 1
    for devices in args.devices:
        for gru in args.gru:
            for num_envs in args.envs:
                config = bench_config(args.algo, gru, num_envs, args)
                result = measure(
                    config,
                    args.updates_per_call,
                    args.min_seconds,
                    devices,
                    args.layout,
                    args.compile_only,
                )
                print(json.dumps(record(args, config, devices, result)), flush=True)


def record(args, config: TrainConfig, devices: int, result: dict) -> dict:
    """The JSON line of one measurement."""
    flops = flops_per_env_step(config)
    rate = result["env_steps_per_s"]
    line = {
        "device": jax.devices()[0].device_kind,
        "platform": jax.devices()[0].platform,
        "jax_version": jax.__version__,
        "algo": args.algo,
        "devices": devices,
        "layout": args.layout,
        "num_envs": config.num_envs,
        "num_steps": args.num_steps,
        "gru": config.network.gru_size,
        "gru_unroll": config.network.gru_unroll,
        "seeds": args.num_seeds,
        "epochs": args.epochs,
        "minibatches": args.minibatches,
        "updates_per_call": args.updates_per_call,
        "env_steps_per_s": None if rate is None else round(rate, 1),
        "compile_s": round(result["compile_s"], 2),
        "timed_calls": result["timed_calls"],
        "temp_gib": result["temp_gib"],
        "flops_per_env_step": round(flops),
    }
    if rate is not None:
        achieved = flops * rate / 1e12
        line["achieved_tflops"] = round(achieved, 4)
        if args.peak_tflops:
            line["peak_fraction"] = round(achieved / args.peak_tflops, 4)
    return line


if __name__ == "__main__":
    main()
