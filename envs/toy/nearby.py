"""A reduced ToyEnv task for quick learning checks: episodes start near the target.

The agent starts in the target's (right) room, at a Manhattan distance of 1 … `start_radius`
cells from it, with any heading and the door closed; everything else is the paper's ToyEnv.
Used with a short time limit so that reaching the target takes a directed policy.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.core import State
from hrl4in_jax.envs.toy import layout
from hrl4in_jax.envs.toy.env import MAX_STEPS, ToyEnv
from hrl4in_jax.envs.toy.starts import make_state


def nearby_start_table(start_radius: int) -> np.ndarray:
    """Every (row, col, orientation, target_row, target_col) with both cells in the right room
    and 1 ≤ |Δrow| + |Δcol| ≤ start_radius.  # [S, 5]"""
    rows = [
        (r, c, o, tr, tc)
        for (r, c) in layout.RIGHT_ROOM
        for (tr, tc) in layout.RIGHT_ROOM
        if 1 <= abs(r - tr) + abs(c - tc) <= start_radius
        for o in range(4)
    ]
    return np.asarray(rows, dtype=np.int32)


class NearbyToyEnv(ToyEnv):
    """`ToyEnv` whose resets sample uniformly among the nearby starts of `nearby_start_table`."""

    def __init__(
        self,
        start_radius: int,
        max_steps: int = MAX_STEPS,
        global_map: bool = False,
        shaped_reward: bool = False,
        shaping_per_cell: float = 0.0,
    ):
        if not isinstance(start_radius, int) or start_radius < 1:
            raise ValueError(f"start_radius: expected a positive integer, got {start_radius!r}")
        super().__init__(max_steps, global_map, shaped_reward, shaping_per_cell)
        self.start_radius = start_radius
        self._starts = jnp.asarray(nearby_start_table(start_radius))

    def reset(self, key: jax.Array) -> State:
        key, start_key = jax.random.split(key)
        row, col, o, tr, tc = self._starts[
            jax.random.randint(start_key, (), 0, self._starts.shape[0])
        ]
        return self.reset_to(make_state(row, col, o, tr, tc), key)
