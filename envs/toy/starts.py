"""Start states of the ToyEnv: any given start, and all 5184 reset configurations."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.toy import layout
from hrl4in_jax.envs.toy.rules import ToyState

_ROOM_COLS = layout.WALL_COL - 1  # 4 columns per room


def make_state(
    row, col, orientation, target_row, target_col, door=layout.DOOR_CLOSED, step_count=0
) -> ToyState:
    """The dynamics state for a given start; accepts ints or (batched) int arrays."""
    as_i32 = lambda x: jnp.asarray(x, jnp.int32)
    return ToyState(
        row=as_i32(row),
        col=as_i32(col),
        orientation=as_i32(orientation),
        door=as_i32(door),
        target_row=as_i32(target_row),
        target_col=as_i32(target_col),
        step_count=as_i32(step_count),
    )


def start_from_index(index: jax.Array) -> ToyState:
    """Decodes a reset configuration index in [0, 5184): (start cell, heading, target cell).

    index = (start_cell · 4 + orientation) · 36 + target_cell, with cells numbered row-major in
    their room (left room cols 1–4, right room cols 6–9, rows 1–9).
    """
    index = jnp.asarray(index, jnp.int32)
    num_cells = len(layout.RIGHT_ROOM)
    target = index % num_cells
    orientation = (index // num_cells) % 4
    start = index // (num_cells * 4)
    return make_state(
        row=1 + start // _ROOM_COLS,
        col=1 + start % _ROOM_COLS,
        orientation=orientation,
        target_row=1 + target // _ROOM_COLS,
        target_col=layout.WALL_COL + 1 + target % _ROOM_COLS,
    )


def all_starts() -> ToyState:
    """Every reset configuration, batched along a leading axis of 5184, in index order."""
    return start_from_index(jnp.arange(layout.NUM_STARTS, dtype=jnp.int32))


def sample_start(key: jax.Array) -> ToyState:
    """A uniformly random reset configuration (each of the 5184 equally likely)."""
    return start_from_index(jax.random.randint(key, (), 0, layout.NUM_STARTS, dtype=jnp.int32))


def start_table() -> np.ndarray:
    """All starts as a numpy table with columns (row, col, orientation, target_row, target_col).

    # [5184, 5]
    """
    s = all_starts()
    return np.stack(
        [np.asarray(x) for x in (s.row, s.col, s.orientation, s.target_row, s.target_col)],
        axis=1,
    )
