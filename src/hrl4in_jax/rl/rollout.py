"""The rollout scan of a recurrent actor-critic over a batch of auto-resetting envs.

One `lax.scan` step: the policy acts on the current observation (its hidden state reset first
where the observation starts an episode), the batched env steps and auto-resets, and, for
bootstrapping on truncation, the critic values the pre-reset final observation with the
episode's own hidden state. Everything stays on device.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import Env, State
from hrl4in_jax.nn.actor_critic import ActorCritic


@struct.dataclass
class RolloutCarry:
    """What one rollout hands the next: env states, hidden states, reset flags, RNG key."""

    env_state: State  # batched over envs
    hidden: jax.Array  # [N, G], the GRU output of the previous step
    reset: jax.Array  # [N] bool, the current observation starts a new episode
    key: jax.Array


@struct.dataclass
class Transition:
    """One rollout step per env; stacked by the scan into leaves `[T, N, ...]`."""

    obs: dict[str, jax.Array]  # the observation acted on
    reset: jax.Array  # obs starts a new episode: the hidden state was zeroed before the step
    action: Any
    log_prob: jax.Array
    value: jax.Array
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    final_value: jax.Array  # value of the pre-reset observation the step ended in (0 if unused)
    metrics: dict[str, jax.Array]  # the env's metrics after the step (episode stats, ...)


def choose(dist: Any, key: jax.Array, greedy: bool) -> Any:
    """The distribution's sample, or with `greedy` (static) its most likely action."""
    return dist.mode() if greedy else dist.sample(key)


def act(
    model: ActorCritic,
    params: Any,
    hidden: jax.Array,
    obs: dict[str, jax.Array],
    reset: jax.Array,
    key: jax.Array,
    greedy: bool = False,
) -> tuple[jax.Array, Any, jax.Array, Any]:
    """One policy step for a batch: `(hidden, dist, value, action)`; shared by the rollout and
    the evaluation."""
    hidden, dist, value = model.apply(params, hidden, obs, reset)
    return hidden, dist, value, choose(dist, key, greedy)


def collect(
    env: Env,
    model: ActorCritic,
    params: Any,
    carry: RolloutCarry,
    num_steps: int,
    *,
    bootstrap_truncation: bool = True,
) -> tuple[RolloutCarry, Transition]:
    """`num_steps` steps of `env` (an `AutoReset`-wrapped env, vmapped here) under `model`.

    With `bootstrap_truncation` the critic also evaluates `info["final_obs"]` every step (one
    extra forward pass), which GAE uses where an episode was truncated. The env's `refresh` runs
    once first (a cached auto-reset's fresh starts; otherwise the identity).
    """
    env_step = jax.vmap(env.step)
    carry = carry.replace(env_state=jax.vmap(env.refresh)(carry.env_state))

    def step(c: RolloutCarry, _):
        key, sample_key = jax.random.split(c.key)
        obs = c.env_state.obs
        hidden, dist, value, action = act(model, params, c.hidden, obs, c.reset, sample_key)
        state = env_step(c.env_state, action)
        if bootstrap_truncation:
            no_reset = jnp.zeros_like(c.reset)
            _, _, final_value = model.apply(params, hidden, state.info["final_obs"], no_reset)
        else:
            final_value = jnp.zeros_like(value)
        transition = Transition(
            obs=obs,
            reset=c.reset,
            action=action,
            log_prob=dist.log_prob(action),
            value=value,
            reward=state.reward,
            terminated=state.terminated,
            truncated=state.truncated,
            final_value=final_value,
            metrics=state.metrics,
        )
        return RolloutCarry(state, hidden, state.done, key), transition

    return jax.lax.scan(step, carry, None, length=num_steps)
