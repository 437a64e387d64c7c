"""The ToyEnv's dynamics, reward and observation as pure `jax.numpy` functions of one env."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.toy import layout

BASE_NOOP, TURN_LEFT, TURN_RIGHT, FORWARD = 0, 1, 2, 3
ARM_NOOP, SLIDE_UP, SLIDE_DOWN = 0, 1, 2
ENERGY_COST = 0.001
SUCCESS_REWARD = 10.0

_FREE = jnp.asarray(layout.FREE)
_DIRS = jnp.asarray(layout.DIRECTIONS)


@struct.dataclass
class ToyState:
    """The grid world's dynamics state (all int32 scalars for one env)."""

    row: jax.Array
    col: jax.Array
    orientation: jax.Array  # 0 east, 1 north, 2 west, 3 south
    door: jax.Array  # 1 closed … 5 open
    target_row: jax.Array
    target_col: jax.Array
    step_count: jax.Array


@struct.dataclass
class ShapedToyState(ToyState):
    """`ToyState` and the episode's start potential φ0 (float32), the state under the authors'
    shaping; without that shaping the env keeps a plain `ToyState` (its leaves as ever).

    φ0 lives in the dynamics state rather than in `State.info` because the auto-reset wrapper
    swaps a new episode's `env_state` in but keeps the finished step's `info`.
    """

    start_potential: jax.Array


def with_start_potential(s: ToyState) -> ShapedToyState:
    """`s` as an episode's start: its fields and φ0 = `potential(s)`."""
    fields = {f.name: getattr(s, f.name) for f in dataclasses.fields(ToyState)}
    return ShapedToyState(**fields, start_potential=potential(s))


def clip_action(action: jax.Array) -> jax.Array:
    """What `step` does with out-of-range commands inside jit: clip each branch to its range."""
    action = jnp.asarray(action, jnp.int32)
    return jnp.stack([jnp.clip(action[0], 0, 3), jnp.clip(action[1], 0, 2)])


def _is_door(row: jax.Array, col: jax.Array) -> jax.Array:
    return (row == layout.DOOR_ROW) & (col == layout.DOOR_COL)


def move_base(s: ToyState, base: jax.Array) -> ToyState:
    """Turns or moves forward; forward into a wall (or the closed door) leaves the agent still."""
    turn = jnp.where(base == TURN_LEFT, 1, jnp.where(base == TURN_RIGHT, 3, 0))
    orientation = (s.orientation + turn) % 4
    d_row, d_col = _DIRS[s.orientation]
    row, col = s.row + d_row, s.col + d_col
    passable = _FREE[row, col] | (_is_door(row, col) & (s.door == layout.DOOR_OPEN))
    go = (base == FORWARD) & passable
    return s.replace(
        row=jnp.where(go, row, s.row),
        col=jnp.where(go, col, s.col),
        orientation=orientation,
    )


def move_arm(s: ToyState, arm: jax.Array) -> ToyState:
    """Slides the door one state up or down, only if the cell in front of the agent is the door."""
    d_row, d_col = _DIRS[s.orientation]
    facing_door = _is_door(s.row + d_row, s.col + d_col)
    delta = jnp.where(arm == SLIDE_UP, 1, jnp.where(arm == SLIDE_DOWN, -1, 0))
    door = jnp.clip(s.door + delta, layout.DOOR_CLOSED, layout.DOOR_OPEN)
    return s.replace(door=jnp.where(facing_door, door, s.door))


def transition(s: ToyState, action: jax.Array) -> ToyState:
    """Base first, then the arm from the new pose; the step counter advances."""
    action = clip_action(action)
    s = move_arm(move_base(s, action[0]), action[1])
    return s.replace(step_count=s.step_count + 1)


def energy(action: jax.Array) -> jax.Array:
    """Number of commanded non-no-op components (even those without effect), as int32."""
    action = clip_action(action)
    return (action[0] != BASE_NOOP).astype(jnp.int32) + (action[1] != ARM_NOOP).astype(jnp.int32)


def at_target(s: ToyState) -> jax.Array:
    return (s.row == s.target_row) & (s.col == s.target_col)


def reward(s: ToyState, action: jax.Array) -> jax.Array:
    """−0.001 per commanded component, +10 on reaching the target (`s` is the new state)."""
    return -ENERGY_COST * energy(action).astype(jnp.float32) + SUCCESS_REWARD * at_target(s).astype(
        jnp.float32
    )


def potential(s: ToyState) -> jax.Array:
    """Cells (and door states) still to go, the authors' shaping potential: in the left room
    agent→door + door states to open + door→target, L1; elsewhere agent→target, L1."""
    l1 = lambda r0, c0, r1, c1: jnp.abs(r0 - r1) + jnp.abs(c0 - c1)
    left = (
        l1(s.row, s.col, layout.DOOR_ROW, layout.DOOR_COL)
        + (layout.DOOR_OPEN - s.door)
        + l1(layout.DOOR_ROW, layout.DOOR_COL, s.target_row, s.target_col)
    )
    right = l1(s.row, s.col, s.target_row, s.target_col)
    return jnp.where(s.col < layout.WALL_COL, left, right).astype(jnp.float32)


def progress(prev: ToyState, s: ToyState) -> jax.Array:
    """How far the step from `prev` to `s` lowered the potential: cells (or door states), ±."""
    return potential(prev) - potential(s)


def start_relative_progress(prev: ShapedToyState, s: ShapedToyState) -> jax.Array:
    """The authors' shaping, (φ_prev − φ_new) / φ0: the step's progress as a share of the
    episode's start potential, so it sums to 1 over a successful episode (φ ends at 0).

    Needs `s.start_potential`. φ0 ≥ 1 at every start a reset samples; for a start placed on
    the target (φ0 = 0) it divides by 1 where the authors' code would divide by zero.
    """
    return progress(prev, s) / jnp.maximum(s.start_potential, 1.0)


def _norm_pos(x: jax.Array) -> jax.Array:
    """Grid coordinate in [0, 10] → [−1, 1].

    Subtracting the midpoint in integers first leaves one correctly rounded division, the same
    with and without jit; x / 5 − 1 rounds twice, and XLA fuses it differently under jit.
    """
    return (x - 5).astype(jnp.float32) / 5.0


def _flag(x: jax.Array) -> jax.Array:
    return jnp.where(x, 1.0, -1.0).astype(jnp.float32)


def sensor(s: ToyState) -> jax.Array:
    """[row, col, heading, door] normalised to [−1, 1]; also the subgoal space.  # [4]"""
    return jnp.stack(
        [
            _norm_pos(s.row),
            _norm_pos(s.col),
            jnp.asarray(layout.HEADING_NORM)[s.orientation],
            (s.door.astype(jnp.float32) - 3.0) / 2.0,
        ]
    )


def auxiliary_sensor(s: ToyState) -> jax.Array:
    """[sin θ, cos θ, target row, target col, door row, door col, in-left-room, at-door-front,
    at-door-front-and-facing], positions normalised, flags as ±1.  # [9]"""
    front_row, front_col, front_o = layout.DOOR_FRONT_LEFT
    at_front = (s.row == front_row) & (s.col == front_col)
    return jnp.stack(
        [
            jnp.asarray(layout.HEADING_SIN)[s.orientation],
            jnp.asarray(layout.HEADING_COS)[s.orientation],
            _norm_pos(s.target_row),
            _norm_pos(s.target_col),
            _norm_pos(jnp.int32(layout.DOOR_ROW)),
            _norm_pos(jnp.int32(layout.DOOR_COL)),
            _flag(s.col < layout.WALL_COL),
            _flag(at_front),
            _flag(at_front & (s.orientation == front_o)),
        ]
    )


def global_map(s: ToyState) -> jax.Array:
    """The paper's 4-channel top-down map: walls, agent (value (o+1)/4), goal, door (d/5).

    # [11, 11, 4]
    """
    zeros = jnp.zeros((layout.SIZE, layout.SIZE), jnp.float32)
    agent = zeros.at[s.row, s.col].set((s.orientation.astype(jnp.float32) + 1.0) / 4.0)
    goal = zeros.at[s.target_row, s.target_col].set(1.0)
    door = zeros.at[layout.DOOR_ROW, layout.DOOR_COL].set(s.door.astype(jnp.float32) / 5.0)
    walls = jnp.asarray(layout.WALLS, jnp.float32)
    return jnp.stack([walls, agent, goal, door], axis=-1)
