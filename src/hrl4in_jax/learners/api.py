"""What every learner gives the run layer and the evaluator.

The run layer vmaps a `Learner`'s pure `init` and `update` over seeds, jits `run_updates` once
for a chunk of K updates, and does logging and checkpointing between chunks; nothing inside
reaches the host. The evaluator runs a learner's `EvalPolicy` (see `eval.episodes`); flat PPO's
and HRL4IN's are `agent_policy` of the agent each trains with.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import State
from hrl4in_jax.rl.agent import Agent, Info

Metrics = dict[str, jax.Array]


def nothing_env_batched(state: Any) -> Any:
    """For learners without an env batch in their state: every leaf is replicated."""
    return jax.tree.map(lambda _: False, state)


class Learner(NamedTuple):
    """`init(key) -> train_state`; `update(train_state) -> (train_state, metrics)`.

    `train_state` is a pytree holding everything a run needs to continue exactly (params,
    optimizer states, env states, recurrent states, RNG keys, the update counter); `metrics` is a
    flat dict of scalars describing that update (losses, finished-episode statistics, ...).
    """

    init: Callable[[jax.Array], Any]
    update: Callable[[Any], tuple[Any, Metrics]]
    env_batched: Callable[[Any], Any] = nothing_env_batched
    """`env_batched(train_state)`: bools like the state, True on the leaves whose leading axis is
    the env batch (what a mesh splits over devices); by default no leaf is."""


def env_batched_fields(state: Any, batched: Any) -> Any:
    """Bools like `state`: `batched` (a pytree prefix of it, bools) broadcast over its leaves."""
    return jax.tree.map(lambda b, sub: jax.tree.map(lambda _: b, sub), batched, state)


def run_updates(learner: Learner, train_state: Any, num_updates: int) -> tuple[Any, Metrics]:
    """`num_updates` updates as one `lax.scan`; metrics come back stacked, leaves `[K]`."""

    def body(state, _):
        return learner.update(state)

    return jax.lax.scan(body, train_state, None, length=num_updates)


class EvalPolicy(NamedTuple):
    """A policy as the evaluator runs it, three pure functions over a batch `[N]` of envs:
    `init(params, first) -> carry`; `act(params, carry, state, key) -> (carry, action, info)`;
    `observe(params, carry, next_state) -> (carry, info)`.

    `params` is the traced part (one seed's network parameters; the evaluation vmaps over
    seeds). `act`'s info holds per env the embodiment `selector` in use, the option's absolute
    `subgoal` (`[N, 0]` without options) and whether an option starts here (`decision`);
    `observe`'s whether the option ended (`option_end`) and reached its subgoal (`reached`).
    """

    init: Callable[[Any, State], Any]
    act: Callable[[Any, Any, State, jax.Array], tuple[Any, jax.Array, Info]]
    observe: Callable[[Any, Any, State], tuple[Any, Info]]


def whole_body_info(num_envs: int, full_body: int) -> Info:
    """`act`'s info of a policy without options that always uses the whole body."""
    return {
        "selector": jnp.full((num_envs,), full_body, jnp.int32),
        "subgoal": jnp.zeros((num_envs, 0), jnp.float32),
        "decision": jnp.zeros((num_envs,), bool),
    }


def agent_policy(agent: Agent, act_info: Callable[[Any, Any], Info]) -> EvalPolicy:
    """`agent` as the evaluator runs it, `act_info(memory, acted)` giving `act`'s info. An agent
    that takes one key gets the evaluator's key itself; one that takes several, splits of it."""

    def init(params, first):
        return agent.init(params, first.obs)

    def act(params, memory, state, key):
        keys = (key,) if agent.num_keys == 1 else tuple(jax.random.split(key, agent.num_keys))
        memory, action, acted = agent.act(params, memory, state.obs, keys)
        return memory, action, act_info(memory, acted)

    return EvalPolicy(init=init, act=act, observe=agent.observe)
