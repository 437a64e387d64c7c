"""The rollout scan of an agent over a batch of auto-resetting envs.

One `lax.scan` step: the agent acts on the current observation, the batched env steps and
auto-resets, and the agent observes the state the step ended in (the pre-reset final
observation, which a truncation bootstraps from) and keeps the step's data for its learner.
Everything stays on device.
"""

from __future__ import annotations

from typing import Any

import jax
from flax import struct

from hrl4in_jax.envs.core import Env, State
from hrl4in_jax.rl.agent import Agent


@struct.dataclass
class RolloutCarry:
    """What one rollout hands the next: env states, the agent's memory, RNG key."""

    env_state: State  # batched over envs
    memory: Any  # the agent's (recurrent states, running options)
    key: jax.Array


@struct.dataclass
class Transition:
    """One rollout step per env; stacked by the scan into leaves `[T, N, ...]`."""

    obs: dict[str, jax.Array]  # the observation acted on
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict[str, jax.Array]  # the env's metrics after the step (episode stats, ...)
    agent: Any  # the agent's data of the step (its `transition`'s): actions, log-probs, values


def collect(
    env: Env, agent: Agent, params: Any, carry: RolloutCarry, num_steps: int
) -> tuple[RolloutCarry, Transition]:
    """`num_steps` steps of `env` (an `AutoReset`-wrapped env, vmapped here) under `agent`,
    after the env's `refresh` (a cached auto-reset's fresh starts; otherwise the identity)."""
    env_step = jax.vmap(env.step)
    carry = carry.replace(env_state=jax.vmap(env.refresh)(carry.env_state))

    def step(c: RolloutCarry, _):
        key, *act_keys = jax.random.split(c.key, 1 + agent.num_keys)
        obs = c.env_state.obs
        memory, action, acted = agent.act(params, c.memory, obs, tuple(act_keys))
        state = env_step(c.env_state, action)
        ended = state.replace(obs=state.info["final_obs"])
        memory, info = agent.observe(params, memory, ended)
        memory, data = agent.transition(params, memory, acted, info, ended)
        transition = Transition(
            obs=obs,
            reward=state.reward,
            terminated=state.terminated,
            truncated=state.truncated,
            metrics=state.metrics,
            agent=data,
        )
        return RolloutCarry(state, memory, key), transition

    return jax.lax.scan(step, carry, None, length=num_steps)
