"""Flat PPO's agent: one recurrent actor-critic, its hidden state reset at episode starts.

`policy_step`, one step of an `ActorCritic` with its sample (or mode) and that sample's
log-prob, is also each HRL4IN level's step: flat PPO is HRL4IN's low level without a high level.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import State
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.rl.agent import Agent, Info, batch_size, no_options


@struct.dataclass
class PolicyStep:
    """What a recurrent policy did at one step (leaves `[N, ...]`), as its learner stores it."""

    reset: jax.Array  # [N] bool, the recurrent state was zeroed before the step
    action: Any
    log_prob: jax.Array
    value: jax.Array


def choose(dist: Any, key: jax.Array, greedy: bool) -> Any:
    """The distribution's sample, or with `greedy` (static) its most likely action."""
    return dist.mode() if greedy else dist.sample(key)


def policy_step(
    model: ActorCritic,
    params: Any,
    hidden: jax.Array,
    obs: dict[str, jax.Array],
    reset: jax.Array,
    key: jax.Array,
    greedy: bool,
    keep: jax.Array | None = None,
) -> tuple[jax.Array, PolicyStep]:
    """One step of `model` for a batch: its new hidden state and its `PolicyStep`; the state
    moves only where `keep` (everywhere when None)."""
    hidden, dist, value = model.apply(params, hidden, obs, reset, keep)
    action = choose(dist, key, greedy)
    return hidden, PolicyStep(reset, action, dist.log_prob(action), value)


def truncation_value(
    model: ActorCritic, params: Any, hidden: jax.Array, ended: State, bootstrap: bool
) -> jax.Array:
    """`[N]` the value of each env's pre-reset final observation (`ended.obs`) from `hidden`,
    which GAE uses where an episode was truncated; zeros when the time limit is terminal."""
    if not bootstrap:
        return jnp.zeros(ended.done.shape, jnp.float32)
    _, _, value = model.apply(params, hidden, ended.obs, jnp.zeros_like(ended.done))
    return value


@struct.dataclass
class FlatMemory:
    """The flat agent's memory (leaves `[N, ...]`)."""

    hidden: jax.Array  # [N, G], the GRU output of the previous step
    episode_start: jax.Array  # [N] bool, the next observation starts an episode


@struct.dataclass
class FlatStep:
    """The flat learner's data of one step (leaves `[N, ...]`)."""

    policy: PolicyStep
    final_value: jax.Array  # value of the pre-reset observation the step ended in (0 if unused)


def flat_agent(
    model: ActorCritic, greedy: bool = False, bootstrap_truncation: bool = False
) -> Agent:
    """`model` as an agent; `params` are its parameters. With `bootstrap_truncation` the
    training step also has the critic value the pre-reset final observation (one extra forward
    pass), which GAE uses where an episode was truncated."""

    def init(params: Any, obs: dict[str, jax.Array]) -> FlatMemory:
        n = batch_size(obs)
        return FlatMemory(model.initial_hidden(n), jnp.ones((n,), bool))

    def act(params, memory: FlatMemory, obs, keys):
        (key,) = keys
        hidden, step = policy_step(
            model, params, memory.hidden, obs, memory.episode_start, key, greedy
        )
        return FlatMemory(hidden, jnp.zeros_like(memory.episode_start)), step.action, step

    def transition(params, memory: FlatMemory, acted: PolicyStep, info: Info, ended: State):
        final_value = truncation_value(model, params, memory.hidden, ended, bootstrap_truncation)
        return memory.replace(episode_start=ended.done), FlatStep(acted, final_value)

    return Agent(num_keys=1, init=init, act=act, observe=no_options, transition=transition)
