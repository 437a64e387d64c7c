"""A plain-Python model of the ToyEnv rules, written from the spec alone (no envs/toy imports).

It is the independent reference the jax env is compared with step by step.
"""

from __future__ import annotations

import dataclasses
import heapq
import math

import numpy as np

GRID = 11
DOOR = (5, 5)
MOVES = {0: (0, 1), 1: (-1, 0), 2: (0, -1), 3: (1, 0)}  # east, north, west, south
TIME_LIMIT = 500


def is_wall(row: int, col: int) -> bool:
    """Border, and column 5 except the door cell."""
    border = row in (0, GRID - 1) or col in (0, GRID - 1)
    return border or (col == 5 and (row, col) != DOOR)


def free_cells() -> list[tuple[int, int]]:
    """Cells an agent may start on: not a wall and not the door."""
    return [
        (r, c) for r in range(GRID) for c in range(GRID) if not is_wall(r, c) and (r, c) != DOOR
    ]


@dataclasses.dataclass
class ModelState:
    row: int
    col: int
    o: int
    door: int
    target_row: int
    target_col: int
    n: int = 0


@dataclasses.dataclass
class Outcome:
    reward: float
    terminated: bool
    truncated: bool
    energy: int


def step(s: ModelState, base: int, arm: int, time_limit: int = TIME_LIMIT) -> Outcome:
    """Advances `s` in place: base (forward sees the old door), then arm from the new pose."""
    energy = int(base != 0) + int(arm != 0)
    if base == 1:
        s.o = (s.o + 1) % 4
    elif base == 2:
        s.o = (s.o - 1) % 4
    elif base == 3:
        dr, dc = MOVES[s.o]
        r, c = s.row + dr, s.col + dc
        if (r, c) == DOOR:
            if s.door == 5:
                s.row, s.col = r, c
        elif not is_wall(r, c):
            s.row, s.col = r, c
    dr, dc = MOVES[s.o]
    if (s.row + dr, s.col + dc) == DOOR:
        if arm == 1:
            s.door = min(s.door + 1, 5)
        elif arm == 2:
            s.door = max(s.door - 1, 1)
    s.n += 1
    success = (s.row, s.col) == (s.target_row, s.target_col)
    reward = -0.001 * energy + (10.0 if success else 0.0)
    return Outcome(reward, success, (not success) and s.n >= time_limit, energy)


def heading(o: int) -> float:
    x = o * math.pi / 2
    return x - 2 * math.pi * math.floor((x + math.pi) / (2 * math.pi))


def _scale(x: float, low: float, high: float) -> float:
    mid, half = (low + high) / 2, (high - low) / 2
    return (x - mid) / half


def sensor(s: ModelState) -> np.ndarray:
    eps = 1e-5
    return np.array(
        [
            _scale(s.row, 0, 10),
            _scale(s.col, 0, 10),
            _scale(heading(s.o), -math.pi - eps, math.pi + eps),
            _scale(s.door, 1, 5),
        ]
    )


def auxiliary_sensor(s: ModelState) -> np.ndarray:
    flag = lambda b: 1.0 if b else -1.0
    at_front = (s.row, s.col) == (5, 4)
    return np.array(
        [
            math.sin(heading(s.o)),
            math.cos(heading(s.o)),
            _scale(s.target_row, 0, 10),
            _scale(s.target_col, 0, 10),
            _scale(DOOR[0], 0, 10),
            _scale(DOOR[1], 0, 10),
            flag(s.col < 5),
            flag(at_front),
            flag(at_front and s.o == 0),
        ]
    )


_WALL_CHANNEL = np.array([[float(is_wall(r, c)) for c in range(GRID)] for r in range(GRID)])


def global_map(s: ModelState) -> np.ndarray:
    """Channels: walls (door cell not a wall), agent at (o + 1)/4, goal 1, door at d/5."""
    m = np.zeros((GRID, GRID, 4))
    m[:, :, 0] = _WALL_CHANNEL
    m[s.row, s.col, 1] = (s.o + 1) / 4
    m[s.target_row, s.target_col, 2] = 1.0
    m[DOOR[0], DOOR[1], 3] = s.door / 5
    return m


def fastest_then_cheapest(start: ModelState) -> tuple[int, int]:
    """(steps, energy) of the fewest-steps path to the target, least energy among those.

    Dijkstra over (row, col, o, door) with lexicographic costs (steps, energy).
    """
    goal = (-1, -1, -1, -1)
    first = (start.row, start.col, start.o, start.door)
    best = {first: (0, 0)}
    heap = [((0, 0), first)]
    while heap:
        cost, node = heapq.heappop(heap)
        if node == goal:
            return cost
        if best[node] < cost:
            continue
        for base in range(4):
            for arm in range(3):
                s = ModelState(*node, start.target_row, start.target_col)
                out = step(s, base, arm)
                nxt = goal if out.terminated else (s.row, s.col, s.o, s.door)
                new = (cost[0] + 1, cost[1] + out.energy)
                if nxt not in best or new < best[nxt]:
                    best[nxt] = new
                    heapq.heappush(heap, (new, nxt))
    raise ValueError(f"target ({start.target_row}, {start.target_col}) unreachable")


def rollout(s: ModelState, actions) -> dict[str, np.ndarray]:
    """Steps `s` through `actions`; per step the state, outcome and observations.  # [T, ...]"""
    rows = []
    for base, arm in actions:
        out = step(s, int(base), int(arm))
        rows.append(
            {
                "pose": (s.row, s.col, s.o, s.door, s.n),
                "reward": out.reward,
                "terminated": out.terminated,
                "truncated": out.truncated,
                "energy": out.energy,
                "sensor": sensor(s),
                "auxiliary_sensor": auxiliary_sensor(s),
                "global_map": global_map(s),
            }
        )
    return {k: np.asarray([r[k] for r in rows]) for k in rows[0]}
