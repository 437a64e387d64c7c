"""A lower bound on HRL4IN's update time on this device, from the work that must run.

For the issue-4 reference (`train_throughput.py --reference --algo hrl4in`: 32 envs × 1024
steps, GRU 512 at both levels, 4 epochs × 32 minibatches): the matmuls of both levels'
replays (the LL's without its chunks' lead-ins, the HL's batched ones over its decisions only)
and of the rollout, at the best rate measured here for a `[B, G] @ [G, 3G]` scan, plus the HL's
serial chain (one batch-1 product forward and one backward per replayed decision) at the
fastest forms measured. Copies, element-wise ops, the optimizer and the env count as free, so
the real update is slower. Prints one JSON line per measured rate, then one with the bound.

    JAX_PLATFORMS=cpu python benchmarks/replay_bound.py
"""

from __future__ import annotations

import argparse
import json
import runpy
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax import xla_flags
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.registry import make_learner
from hrl4in_jax.rl.hrl_agent import hrl_agent
from hrl4in_jax.rl.rollout import collect

# the configs that `train_throughput.py` measures (a sibling script, not a module)
bench_config = runpy.run_path(str(Path(__file__).with_name("train_throughput.py")))["bench_config"]
CHAIN_STEPS = 340  # a batch-1 chain about as long as one reference HL replay


def best_seconds(fn, *args, repeats: int = 5) -> float:
    """The fastest of `repeats` calls after a warm-up one (a shared box's noise only adds time)."""
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - start)
    return min(times)


def squash(g: jax.Array, size: int) -> jax.Array:
    """A GRU-like element-wise step on `[B, 3G]` so the product feeds the next step."""
    return jnp.tanh(g[..., :size] + g[..., size : 2 * size] * g[..., 2 * size :] * 1e-3)


def matmul_rate(batch: int, size: int, steps: int = 64) -> float:
    """GFLOP/s of a `steps`-long scan of `[batch, G] @ [G, 3G]`."""
    kernel = jax.random.normal(jax.random.PRNGKey(0), (size, 3 * size)) / np.sqrt(size)
    run = jax.jit(
        lambda h, k: jax.lax.scan(lambda h, _: (squash(h @ k, size), None), h, None, steps)[0]
    )
    seconds = best_seconds(run, jnp.zeros((batch, size)), kernel) / steps
    return 2 * batch * size * 3 * size / seconds / 1e9


def chain_step_us(size: int) -> tuple[float, float]:
    """µs a step of the fastest batch-1 forms: forward `h @ K`, backward over K's rows."""
    kernel = jax.random.normal(jax.random.PRNGKey(1), (size, 3 * size)) / np.sqrt(size)

    def loop(step):
        body = lambda _, h: step(h, kernel)  # noqa: E731
        return jax.jit(lambda h: jax.lax.fori_loop(0, CHAIN_STEPS, body, h))

    forward = loop(lambda h, k: squash(h @ k, size))
    backward = loop(lambda h, k: jnp.tanh(jnp.einsum("gk,bk->bg", k, jnp.tile(h, 3))))
    h = jnp.full((1, size), 0.01)
    return tuple(best_seconds(f, h) / CHAIN_STEPS * 1e6 for f in (forward, backward))


def replay_decisions(config) -> int:
    """HL decisions in one rollout of a fresh policy (what the HL replays each epoch)."""
    setup = hrl4in.make_setup(config)
    state = make_learner(config).init(jax.random.PRNGKey(config.seed))
    agent, carry = hrl_agent(setup), state.carry
    rollout = jax.jit(
        lambda s, c: collect(setup.env, agent, (s.hl_params, s.ll_params), c, config.num_steps)[1]
    )
    return int(jnp.sum(rollout(state, carry).agent.decision))


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--num-steps", type=int, default=1024)
    parser.add_argument("--gru", type=int, default=512)
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--minibatches", type=int, default=32)
    args = parser.parse_args()
    args.num_seeds, args.gru_unroll = 1, 1
    config = bench_config("hrl4in", args.gru, args.envs, args)
    g, h = config.network.gru_size, config.network.hidden_size
    device = {"device": jax.devices()[0].device_kind, "jax_version": jax.__version__}

    rates = {b: matmul_rate(b, g) for b in (64, 1024)}
    forward_us, backward_us = chain_step_us(g)
    for b, rate in rates.items():
        print(json.dumps({**device, "measure": "matmul_scan", "batch": b, "gflops": rate}))
    print(json.dumps({**device, "measure": "chain_step_us", "forward": forward_us,
                      "backward": backward_us}))  # fmt: skip

    steps = config.num_envs * config.num_steps
    decisions = replay_decisions(config)
    epochs = config.ppo.update_epochs
    replay = 18 * g * (g + h)  # one env step's fwd + bwd matmul FLOPs: recurrent, input, grads
    hl_batched = 18 * g * h + 6 * g * g  # the HL's without its serial products
    rollout = 2 * 6 * g * (g + h)  # both levels' forward, the HL's queried at every step
    flops = epochs * (steps * replay + decisions * hl_batched) + steps * rollout
    seconds = {
        "matmuls_s": flops / (max(rates.values()) * 1e9),
        "hl_chain_s": epochs * decisions * (forward_us + backward_us) * 1e-6,
    }
    total = sum(seconds.values())
    print(json.dumps({**device, "measure": "bound", "num_envs": config.num_envs,
                      "num_steps": config.num_steps, "gru": g, "hl_decisions": decisions,
                      **{k: round(v, 2) for k, v in seconds.items()},
                      "update_s_at_least": round(total, 2),
                      "env_steps_per_s_at_most": round(steps / total, 1)}))  # fmt: skip


if __name__ == "__main__":
    main()
