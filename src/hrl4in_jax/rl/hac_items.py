"""HAC's replay items, relabelled at sample time from rows of closed sequences.

Every row (one attempt of a level: s, hindsight action, s', what it achieved) stands for a fixed
set of virtual items, as the official code materialises them when a sequence closes:
- choice 0: the hindsight action item, with the level's own goal;
- choices 1 … m, m = min(her_goals, L) for a sequence of length L: hindsight goal items, with goal
  ach(s'_j) of row j of the same sequence; choice 1 takes the final row (always one of the
  official goals), the others a row uniform in the sequence;
- choice m + 1, where the row is flagged: the subgoal-testing penalty item (the proposed
  subgoal, the level's goal, target -H).
Rewards are recomputed with the level's goal test: 0 where the goal is reached at s' (finished,
no bootstrap), else -1. Sampling a row ∝ its number of items and a choice uniformly gives the
official mixture of items; the difference is that the official code draws the n goal rows once
per sequence, this draws them per item.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from hrl4in_jax.rl import row_ring
from hrl4in_jax.rl.row_ring import RowRing

ACTION, HINDSIGHT_GOAL, PENALTY = 0, 1, 2  # item kinds
Reached = Callable[[jax.Array, jax.Array], jax.Array]  # (goal, achieved) -> bool


class HACRow(NamedTuple):
    """One attempt of a level, as stored (one env's row; leaves batched in a ring)."""

    state: jax.Array  # [S]
    action: jax.Array  # [A] level 0: the action executed; level 1: the hindsight action
    proposed: jax.Array  # [A] the action the level proposed (a penalty item's action)
    next_state: jax.Array  # [S]
    achieved: jax.Array  # [D] the level's achieved goal at next_state
    goal: jax.Array  # [D] the goal the level was given (level 0: the subgoal)
    origin: jax.Array  # [D] the level's achieved goal at state
    penalty: jax.Array  # bool, a tested subgoal missed after all its attempts (level 1)
    floor: jax.Array  # bool, the step ended the episode without the end goal (target -H)


class Items(NamedTuple):
    """A batch `[B]` of transitions ready for the critic and actor."""

    state: jax.Array
    action: jax.Array
    next_state: jax.Array
    goal: jax.Array
    reward: jax.Array  # 0 or -1 (-H for penalties)
    finished: jax.Array  # bool: no bootstrap
    floor: jax.Array  # bool: the target is -H
    kind: jax.Array  # int32: ACTION, HINDSIGHT_GOAL or PENALTY
    goal_from_start: jax.Array  # distance of the goal from where the sequence began


def box_reached(threshold: jax.Array) -> Reached:
    """HAC's goal test: `|achieved - goal| <= threshold` in every dimension."""
    return lambda goal, achieved: jnp.all(jnp.abs(achieved - goal) <= threshold, axis=-1)


def num_items(ring: RowRing, her_goals: int) -> jax.Array:
    """`[N, C]` int32: each live row's number of virtual items (0 for the others)."""
    extra = jnp.minimum(ring.seq_len, her_goals) + ring.rows.penalty.astype(jnp.int32)
    return jnp.where(row_ring.live(ring), 1 + extra, 0)


def items_at(
    ring: RowRing,
    env: jax.Array,
    slot: jax.Array,
    choice: jax.Array,
    goal_row: jax.Array,
    her_goals: int,
    reached: Reached,
    horizon: float,
) -> Items:
    """The items `choice [B]` of the rows in `slot [B]` of envs `env [B]`; a hindsight goal item
    other than choice 1 takes the goal of row `goal_row [B]` (0 … L-1) of the sequence."""
    row = jax.tree.map(lambda x: x[env, slot], ring.rows)
    start = ring.seq_start[env, slot]
    length = ring.seq_len[env, slot]
    her = jnp.minimum(length, her_goals)
    kind = jnp.where(choice == 0, ACTION, jnp.where(choice <= her, HINDSIGHT_GOAL, PENALTY))
    goal_row = jnp.where(choice == 1, length - 1, goal_row)
    hindsight = row_ring.gather(ring, env, start + goal_row).achieved
    is_goal = (kind == HINDSIGHT_GOAL)[:, None]
    goal = jnp.where(is_goal, hindsight, row.goal)
    penalty = kind == PENALTY
    hit = reached(goal, row.achieved) & ~penalty
    origin = row_ring.gather(ring, env, start).origin
    return Items(
        state=row.state,
        action=jnp.where(penalty[:, None], row.proposed, row.action),
        next_state=row.next_state,
        goal=goal,
        reward=jnp.where(penalty, -horizon, jnp.where(hit, 0.0, -1.0)),
        finished=hit | penalty,
        floor=penalty | (row.floor & ~hit),
        kind=kind,
        goal_from_start=jnp.linalg.norm(goal - origin, axis=-1),
    )


def sample_items(
    key: jax.Array,
    ring: RowRing,
    cumulative: jax.Array,
    batch: int,
    her_goals: int,
    reached: Reached,
    horizon: float,
) -> tuple[Items, jax.Array]:
    """`batch` items drawn as the official buffer would (see the module docstring), from the
    running sum `cumulative` of `num_items(ring, her_goals)`; and whether the ring had any."""
    row_key, choice_key, goal_key = jax.random.split(key, 3)
    env, slot, any_items = row_ring.draw(row_key, cumulative, ring.capacity, batch)
    length = jnp.maximum(ring.seq_len[env, slot], 1)
    penalty = ring.rows.penalty[env, slot].astype(jnp.int32)
    choices = 1 + jnp.minimum(length, her_goals) + penalty
    choice = jax.random.randint(choice_key, (batch,), 0, choices)
    goal_row = jax.random.randint(goal_key, (batch,), 0, length)
    items = items_at(ring, env, slot, choice, goal_row, her_goals, reached, horizon)
    return items, any_items
