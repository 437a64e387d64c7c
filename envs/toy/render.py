"""A matplotlib picture of the ToyEnv: walls, door state, agent and heading, goal, subgoals.

Works headless: figures are built with `matplotlib.figure.Figure` (no pyplot, no GUI backend)
and saved with the Agg renderer. Artists carry a `gid` ("agent", "heading", "goal", "door",
"trajectory", "subgoal") so that notebooks and tests can find them.
"""

from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, Rectangle

from hrl4in_jax.envs.core import State
from hrl4in_jax.envs.toy import layout
from hrl4in_jax.envs.toy.rules import ToyState

WALL_COLOR, FLOOR_COLOR, GRID_COLOR = "#4a4a4a", "#f7f7f2", "#d0d0c8"
DOOR_CLOSED_COLOR, DOOR_OPEN_COLOR = np.array([0.55, 0.27, 0.07]), np.array([0.93, 0.87, 0.75])
AGENT_COLOR, GOAL_COLOR, PATH_COLOR, SUBGOAL_COLOR = "#1f5fbf", "#2a9d3a", "#7aa6e6", "#e07b00"


def _as_numpy_states(states: State | ToyState) -> dict[str, np.ndarray]:
    """The dynamics fields as int arrays with a leading time axis.  # [T]"""
    s = states.env_state if isinstance(states, State) else states
    fields = jax.device_get(s)
    return {
        name: np.atleast_1d(np.asarray(getattr(fields, name))).astype(int)
        for name in ("row", "col", "orientation", "door", "target_row", "target_col")
    }


def subgoal_to_grid(subgoal: np.ndarray) -> np.ndarray:
    """Normalised sensor-space subgoals [row, col, heading, door] → grid (row, col, θ rad, door).

    # [..., 4]
    """
    g = np.asarray(subgoal, dtype=np.float64)
    return np.stack(
        [
            (g[..., 0] + 1) * 5,
            (g[..., 1] + 1) * 5,
            g[..., 2] * layout.HEADING_RANGE,
            g[..., 3] * 2 + 3,
        ],
        axis=-1,
    )


def _heading_arrow(col: float, row: float, theta: float, length: float, **style) -> FancyArrow:
    """An arrow from a cell centre along heading θ (east 0, north π/2; rows grow downwards)."""
    d_col, d_row = np.cos(theta) * length, -np.sin(theta) * length
    return FancyArrow(
        col, row, d_col, d_row, width=0.06, head_width=0.28, head_length=0.22, **style
    )


def _draw_world(ax: Axes, door: int) -> None:
    for r in range(layout.SIZE):
        for c in range(layout.SIZE):
            color = WALL_COLOR if layout.WALLS[r, c] else FLOOR_COLOR
            ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fc=color, ec=GRID_COLOR, lw=0.5))
    openness = (door - layout.DOOR_CLOSED) / (layout.DOOR_OPEN - layout.DOOR_CLOSED)
    color = (1 - openness) * DOOR_CLOSED_COLOR + openness * DOOR_OPEN_COLOR
    ax.add_patch(
        Rectangle(
            (layout.DOOR_COL - 0.5, layout.DOOR_ROW - 0.5), 1, 1, fc=color, ec="k", lw=1, gid="door"
        )
    )
    label = "open" if door == layout.DOOR_OPEN else f"d={door}"
    ax.text(layout.DOOR_COL, layout.DOOR_ROW, label, ha="center", va="center", fontsize=6)


def draw(ax: Axes, states: State | ToyState, subgoals: np.ndarray | None = None) -> Axes:
    """Draws one state, or a trajectory (fields with a leading time axis), onto `ax`.

    The world (door state) and the agent are those of the last state; earlier states draw the
    path. `subgoals` are absolute subgoals in the normalised sensor space, [4] or [K, 4].
    """
    s = _as_numpy_states(states)
    last = {k: int(v[-1]) for k, v in s.items()}
    _draw_world(ax, last["door"])
    if len(s["row"]) > 1:
        ax.plot(s["col"], s["row"], "-o", color=PATH_COLOR, ms=3, lw=1.5, gid="trajectory")
    ax.plot(
        last["target_col"], last["target_row"], "*", color=GOAL_COLOR, ms=16, mec="k", gid="goal"
    )
    agent = (last["col"], last["row"])
    ax.add_patch(Circle(agent, 0.3, fc=AGENT_COLOR, ec="k", lw=0.8, gid="agent"))
    theta = float(layout.HEADING_RAD[last["orientation"]])
    ax.add_patch(_heading_arrow(*agent, theta, 0.25, color="k", gid="heading"))
    if subgoals is not None:
        for row, col, sub_theta, door in subgoal_to_grid(np.atleast_2d(subgoals)):
            ax.add_patch(
                _heading_arrow(
                    col, row, sub_theta, 0.25, color=SUBGOAL_COLOR, alpha=0.8, gid="subgoal"
                )
            )
            ax.text(col + 0.3, row - 0.3, f"{door:.1f}", color=SUBGOAL_COLOR, fontsize=6)
    ax.set_xlim(-0.5, layout.SIZE - 0.5)
    ax.set_ylim(layout.SIZE - 0.5, -0.5)  # row 0 at the top
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


def render(
    states: State | ToyState,
    subgoals: np.ndarray | None = None,
    title: str | None = None,
    path: str | Path | None = None,
    size_in: float = 4.0,
) -> Figure:
    """A figure of a state or trajectory (see `draw`); also saved to `path` if given (PNG, …)."""
    fig = Figure(figsize=(size_in, size_in), layout="constrained")
    ax = draw(fig.add_subplot(), states, subgoals)
    if title:
        ax.set_title(title, fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
