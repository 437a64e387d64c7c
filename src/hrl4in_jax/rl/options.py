"""Option bookkeeping of a two-level learner, as data in the scan carry.

An option starts where `need_decision` is set (episode start, or the previous option ended): the
HL's relative subgoal g and selector e become the absolute target x* = x + g ⊙ m_sg(e) and the
masks. It ends when the subgoal is reached, after `option_len` LL steps, or at an episode end.
Everything changes with `jnp.where`; nothing branches on traced values.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import SubgoalSpace


@struct.dataclass
class Options:
    """The running option of each env (leaves `[N, ...]`)."""

    subgoal_abs: jax.Array  # [N, D] x*, in the env's normalised units
    selector: jax.Array  # [N] int32
    length: jax.Array  # [N] int32, LL steps taken in this option
    need_decision: jax.Array  # [N] bool, the next step starts a new option


def no_options(num_envs: int, dim: int) -> Options:
    """Before the first step: every env needs a decision."""
    return Options(
        subgoal_abs=jnp.zeros((num_envs, dim), jnp.float32),
        selector=jnp.zeros((num_envs,), jnp.int32),
        length=jnp.zeros((num_envs,), jnp.int32),
        need_decision=jnp.ones((num_envs,), bool),
    )


def masks(space: SubgoalSpace, selector: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(action mask [N, A], subgoal mask [N, D]) of each env's selector."""
    return jnp.asarray(space.action_masks)[selector], jnp.asarray(space.subgoal_masks)[selector]


def start(
    space: SubgoalSpace, opt: Options, x: jax.Array, subgoal_rel: jax.Array, selector: jax.Array
) -> Options:
    """Starts new options where `opt.need_decision`, from the HL's sample; keeps the others."""
    decision = opt.need_decision
    selector = jnp.where(decision, selector.astype(jnp.int32), opt.selector)
    _, subgoal_mask = masks(space, selector)
    target = x + subgoal_rel * subgoal_mask
    return Options(
        subgoal_abs=jnp.where(decision[:, None], target, opt.subgoal_abs),
        selector=selector,
        length=jnp.where(decision, 0, opt.length),
        need_decision=decision,
    )


def advance(
    space: SubgoalSpace, opt: Options, x_next: jax.Array, episode_done: jax.Array, option_len: int
) -> tuple[Options, jax.Array, jax.Array]:
    """After one LL step to `x_next`: returns (options, option ended, subgoal reached) per env.

    `x_next` must be the pre-reset point where the episode ended (the auto-reset final obs).
    """
    _, subgoal_mask = masks(space, opt.selector)
    length = opt.length + 1
    reached = space.reached(opt.subgoal_abs, x_next, subgoal_mask)
    ended = reached | (length >= option_len) | episode_done
    return opt.replace(length=length, need_decision=ended), ended, reached


def ll_inputs(space: SubgoalSpace, opt: Options, obs: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """What the LL sees besides the env obs `obs`: masked relative subgoal and both masks."""
    action_mask, subgoal_mask = masks(space, opt.selector)
    return {
        "subgoal": space.relative(opt.subgoal_abs, obs) * subgoal_mask,
        "subgoal_mask": subgoal_mask,
        "action_mask": action_mask,
    }
