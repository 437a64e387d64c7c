"""The ToyEnv's fixed world: the 11×11 two-room map, the door, headings and the start sets."""

from __future__ import annotations

import numpy as np

SIZE = 11
DOOR_ROW, DOOR_COL = 5, 5
WALL_COL = 5
NUM_DOOR_STATES = 5  # 1 closed … 5 open
DOOR_CLOSED, DOOR_OPEN = 1, NUM_DOOR_STATES

# Orientation o: 0 east, 1 north, 2 west, 3 south; (d_row, d_col) per orientation.
DIRECTIONS = np.array([[0, 1], [-1, 0], [0, -1], [1, 0]], dtype=np.int32)


def _wrap(x: np.ndarray) -> np.ndarray:
    """Wraps angles to [-π, π) as the authors' code does: x − 2π·floor((x + π) / 2π)."""
    return x - 2 * np.pi * np.floor((x + np.pi) / (2 * np.pi))


# Heading per orientation, computed in float64 like the original and then stored as float32:
# east 0, north π/2, west −π, south −π/2.
HEADING_RAD_F64 = _wrap(np.arange(4) * np.pi / 2)
HEADING_RAD = HEADING_RAD_F64.astype(np.float32)
HEADING_RANGE = np.pi + 1e-5  # half-range of the heading's normalisation
HEADING_NORM = (HEADING_RAD_F64 / HEADING_RANGE).astype(np.float32)
HEADING_SIN = np.sin(HEADING_RAD_F64).astype(np.float32)
HEADING_COS = np.cos(HEADING_RAD_F64).astype(np.float32)


def _free_map() -> np.ndarray:
    free = np.ones((SIZE, SIZE), dtype=bool)
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False
    free[:, WALL_COL] = False
    return free


# True where the agent may stand regardless of the door; the door cell is False here and is
# passable only when the door is open.
FREE = _free_map()
WALLS = ~FREE
WALLS[DOOR_ROW, DOOR_COL] = False  # the door cell is not a wall (drawn as the door)

LEFT_ROOM = [(r, c) for r in range(1, SIZE - 1) for c in range(1, WALL_COL)]
RIGHT_ROOM = [(r, c) for r in range(1, SIZE - 1) for c in range(WALL_COL + 1, SIZE - 1)]
NUM_STARTS = len(LEFT_ROOM) * 4 * len(RIGHT_ROOM)  # 36 cells × 4 headings × 36 targets = 5184

# The cells from which the door can be worked, and the heading that faces it there.
DOOR_FRONT_LEFT = (DOOR_ROW, DOOR_COL - 1, 0)
DOOR_FRONT_RIGHT = (DOOR_ROW, DOOR_COL + 1, 2)
