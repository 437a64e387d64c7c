"""Exact solver of the ToyEnv: optimal steps-to-goal and an optimal action for every state.

A backward breadth-first search over (row, col, orientation, door) for every target cell at once,
on the transition table of the env's own `rules.transition` (so the solver cannot drift from the
env). Step counts are episode lengths as the env counts them: the step that reaches the target is
included. Among the fastest actions the solver prefers the least energy over the rest of the path
(then the lowest action index): of all fastest paths it follows one with the highest return.
Tables are built once with numpy (well under a second) and cached; the lookups below embed them
as constants in whatever function traces them.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.toy import layout, rules, starts
from hrl4in_jax.envs.toy.rules import ToyState

UNREACHABLE = np.iinfo(np.int16).max  # step count of states from which a target cannot be reached
NUM_ARM = 3
NUM_ACTIONS = 4 * NUM_ARM  # flat action index = base · 3 + arm
_STATE_SHAPE = (layout.SIZE, layout.SIZE, 4, layout.NUM_DOOR_STATES)  # (row, col, o, door − 1)
NUM_STATES = int(np.prod(_STATE_SHAPE))


@dataclasses.dataclass(frozen=True)
class Solution:
    """Optimal step counts and actions, indexed [target_row, target_col, row, col, o, door − 1].

    `steps` is the number of env steps to reach the target (0 on it; `UNREACHABLE` for an agent
    inside a wall and for a target in a wall); `action` is the flat optimal action base · 3 + arm
    (0 where there is none to take).
    """

    steps: np.ndarray  # [11, 11, 11, 11, 4, 5] int16
    action: np.ndarray  # [11, 11, 11, 11, 4, 5] int8


def _grid_states() -> ToyState:
    """Every (row, col, o, door) in flat index order, batched.  # [NUM_STATES]"""
    row, col, o, door = np.unravel_index(np.arange(NUM_STATES), _STATE_SHAPE)
    zeros = np.zeros_like(row)  # target and step count: the transition ignores them
    return starts.make_state(row, col, o, zeros, zeros, door + layout.DOOR_CLOSED, zeros)


@jax.jit
def _next_states() -> jax.Array:
    """Flat index of the successor of every state under every flat action.  # [NUM_STATES, 12]"""
    actions = jnp.stack(jnp.divmod(jnp.arange(NUM_ACTIONS), NUM_ARM), axis=-1)  # [12, 2]
    per_action = jax.vmap(rules.transition, in_axes=(None, 0))
    nxt = jax.vmap(per_action, in_axes=(0, None))(_grid_states(), actions)
    index = (nxt.row * layout.SIZE + nxt.col) * 4 + nxt.orientation
    return index * layout.NUM_DOOR_STATES + nxt.door - layout.DOOR_CLOSED


def _energy_per_action() -> np.ndarray:
    base, arm = np.divmod(np.arange(NUM_ACTIONS), NUM_ARM)
    return (base != rules.BASE_NOOP).astype(np.int32) + (arm != rules.ARM_NOOP)  # [12]


def _bellman_until_fixed(value: np.ndarray, fixed: np.ndarray, backup) -> np.ndarray:
    """Repeats `value = where(fixed, value, backup(value))` until nothing changes."""
    while True:
        new = np.where(fixed, value, backup(value))
        if np.array_equal(new, value):
            return value
        value = new


@functools.cache
def solve() -> Solution:
    """Optimal steps and actions for every target cell and every state (cached, read-only).

    Safe to call first inside a trace (e.g. from `optimal_action` in a scan): the transition
    table comes from running the compiled executable, which takes no traced input.
    """
    nxt = np.asarray(_next_states.lower().compile()())  # [S, 12]
    cell = np.arange(NUM_STATES) // (4 * layout.NUM_DOOR_STATES)  # row · 11 + col of each state
    standable = layout.FREE.ravel().copy()
    standable[layout.DOOR_ROW * layout.SIZE + layout.DOOR_COL] = True
    valid = standable[cell][:, None]  # [S, 1]: the agent is not inside a wall
    at_target = valid & (cell[:, None] == np.arange(layout.SIZE**2)[None, :])  # [S, T]
    inf = np.int32(UNREACHABLE)

    # Backward BFS, one layer per sweep: steps(s) = 1 + min_a steps(next(s, a)), 0 at the target.
    steps = _bellman_until_fixed(
        np.where(at_target, 0, inf).astype(np.int32),
        at_target | ~valid,
        lambda v: np.minimum(v, 1 + v[nxt].min(axis=1)),
    )
    fastest = (1 + steps[nxt] == steps[:, None]) & (steps[:, None] < inf)  # [S, 12, T]

    # Among the fastest actions, the least energy spent over the rest of the path.
    big = np.int32(4 * UNREACHABLE)
    step_energy = np.where(fastest, _energy_per_action()[:, None], big).astype(np.int32)
    no_path = ~fastest.any(axis=1)
    path_energy = _bellman_until_fixed(
        np.where(at_target, 0, big).astype(np.int32),
        at_target | no_path,
        lambda e: (step_energy + e[nxt]).min(axis=1),
    )
    cost = step_energy + path_energy[nxt]  # [S, 12, T]
    action = np.where(at_target | no_path, 0, cost.argmin(axis=1))

    shape = (layout.SIZE, layout.SIZE, *_STATE_SHAPE)
    by_target = lambda x, dtype: np.ascontiguousarray(x.T, dtype).reshape(shape)
    solution = Solution(steps=by_target(steps, np.int16), action=by_target(action, np.int8))
    for table in (solution.steps, solution.action):
        table.flags.writeable = False
    return solution


def _index(s: ToyState) -> tuple[jax.Array, ...]:
    return (s.target_row, s.target_col, s.row, s.col, s.orientation, s.door - layout.DOOR_CLOSED)


def optimal_steps(s: ToyState) -> jax.Array:
    """Optimal episode length from `s` to its target (success step included); jit/vmap-able."""
    return jnp.asarray(solve().steps)[_index(s)].astype(jnp.int32)


def optimal_action(s: ToyState) -> jax.Array:
    """The solver's action [base, arm] at `s` for its target; jit/vmap-able.  # [..., 2]"""
    flat = jnp.asarray(solve().action)[_index(s)].astype(jnp.int32)
    return jnp.stack(jnp.divmod(flat, NUM_ARM), axis=-1)


def optimal_steps_per_start() -> np.ndarray:
    """Optimal episode length of each of the 5184 reset configurations, in index order.

    # [5184] int; mean 15.229 (min 6, max 23), i.e. 14.229 steps before the success step.
    """
    table = starts.start_table()
    row, col, o, target_row, target_col = table.T
    closed = np.zeros_like(row)  # door index 0: closed
    return solve().steps[target_row, target_col, row, col, o, closed].astype(np.int64)
