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
    """The dynamics state for a given start; accepts ints or (batched) int arrays.

    Every field is broadcast to the common batch shape (e.g. the default door of a batch of
    starts), so the result can be vmapped over.
    """
    fields = (row, col, orientation, door, target_row, target_col, step_count)
    shape = np.broadcast_shapes(*(np.shape(x) for x in fields))
    as_i32 = lambda x: jnp.broadcast_to(jnp.asarray(x, jnp.int32), shape)
    return ToyState(*(as_i32(x) for x in fields))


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


def uniform_index(bits: jax.Array, n: int) -> jax.Array:
    """⌊bits · n / 2³²⌋ for uint32 `bits` and n ≤ 2¹⁶, without 64-bit arithmetic.

    Each index in [0, n) is hit by ⌊2³²/n⌋ or ⌈2³²/n⌉ of the 2³² inputs (a relative bias below
    n/2³², 1.2e-6 for the 5184 starts); one random word and no division, unlike `randint`, which
    cost a third of the auto-reset toy env's step.
    """
    if not 0 < n <= 1 << 16:
        raise ValueError(f"n: expected an integer in [1, 65536], got {n}")
    bits = jnp.asarray(bits, jnp.uint32)
    high, low = bits >> 16, bits & 0xFFFF
    return ((high * n + ((low * n) >> 16)) >> 16).astype(jnp.int32)


def sample_start(key: jax.Array) -> ToyState:
    """A uniformly random reset configuration (each of the 5184 equally likely up to 1.2e-6)."""
    return start_from_index(uniform_index(jax.random.bits(key, (), jnp.uint32), layout.NUM_STARTS))


def start_table() -> np.ndarray:
    """All starts as a numpy table with columns (row, col, orientation, target_row, target_col).

    # [5184, 5]
    """
    s = all_starts()
    return np.stack(
        [np.asarray(x) for x in (s.row, s.col, s.orientation, s.target_row, s.target_col)],
        axis=1,
    )
