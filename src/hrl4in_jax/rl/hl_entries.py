"""The HL's training entries of one rollout, kept as the authors' asynchronous storage keeps them.

An option enters the update of the rollout in which it *ends*, with all of its env rewards: one
still running at a rollout's end is deferred, and its decision (made with the parameters of its
own rollout) is carried in `HLRecord` to the next rollout, where it becomes row 0 of the HL's
rows `[T + 1, N]`. No option is bootstrapped from a value in its own middle.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import select_envs


@struct.dataclass
class HLRecord:
    """The running option's HL decision and its env reward so far (leaves `[N, ...]`)."""

    obs: dict[str, jax.Array]  # the observation the HL decided on
    hidden: jax.Array  # [N, G] the HL's recurrent state before that decision
    reset: jax.Array  # [N] the HL's recurrent state was zeroed before that decision
    action: Any
    log_prob: jax.Array
    value: jax.Array
    reward: jax.Array  # [N] env reward summed over the option's steps so far


def record_decision(record: HLRecord, decision: jax.Array, decided: HLRecord) -> HLRecord:
    """The record once the HL has acted: `decided` (a new decision's record, reward 0) where an
    option starts here (`decision [N]`), the old record elsewhere."""
    return select_envs(decision, decided, record)


def record_reward(record: HLRecord, reward: jax.Array) -> HLRecord:
    """The record after an env step: the step's env `reward [N]` added."""
    return record.replace(reward=record.reward + reward)


@struct.dataclass
class HLRows:
    """The HL's rows of one rollout, leaves `[T + 1, N, ...]`: row 0 the option carried in from
    the last rollout (a decision only where one was), then one row per env step."""

    obs: dict[str, jax.Array]
    reset: jax.Array  # the HL's recurrent state is zeroed at this decision
    action: Any
    log_prob: jax.Array
    value: jax.Array
    decision: jax.Array  # an option's decision is on this row
    reward: jax.Array  # env reward (row 0: the carried option's reward before this rollout)
    steps: jax.Array  # int32 env steps the row stands for (row 0: the carried option's so far)
    terminated: jax.Array
    truncated: jax.Array
    final_value: jax.Array  # HL value of the pre-reset final obs (truncation bootstrap)


def hl_rows(
    record: HLRecord,
    carried: jax.Array,
    carried_steps: jax.Array,
    obs: dict[str, jax.Array],
    reset: jax.Array,
    action: Any,
    log_prob: jax.Array,
    value: jax.Array,
    decision: jax.Array,
    reward: jax.Array,
    terminated: jax.Array,
    truncated: jax.Array,
    final_value: jax.Array,
) -> HLRows:
    """Row 0 from `record` (a decision where `carried [N]`: an option ran across the boundary,
    `carried_steps [N]` steps of it before), then the rollout's per-step leaves `[T, N, ...]`."""
    prepend = lambda first, rest: jnp.concatenate([first[None].astype(rest.dtype), rest], axis=0)
    false = jnp.zeros_like(carried)
    return HLRows(
        obs=jax.tree.map(prepend, record.obs, obs),
        reset=prepend(record.reset, reset),
        action=jax.tree.map(prepend, record.action, action),
        log_prob=prepend(record.log_prob, log_prob),
        value=prepend(record.value, value),
        decision=prepend(carried, decision),
        reward=prepend(jnp.where(carried, record.reward, 0.0), reward),
        steps=prepend(carried_steps, jnp.ones(reward.shape, jnp.int32)),
        terminated=prepend(false, terminated),
        truncated=prepend(false, truncated),
        final_value=prepend(jnp.zeros_like(record.value), final_value),
    )


def trained_decisions(decision: jax.Array, running: jax.Array) -> jax.Array:
    """`[T, N]` the decisions whose option ends in this rollout: all but each env's last one
    where an option still runs at the end (`running [N]`), which is deferred."""
    later = jnp.cumsum(decision[::-1].astype(jnp.int32), axis=0)[::-1] - decision  # decisions after
    last = decision & (later == 0)
    return decision & ~(last & running[None])
