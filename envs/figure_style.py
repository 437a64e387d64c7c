"""What every env's figures share: selector colours, a top-down selector scatter, saving."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

SELECTOR_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")


def save(fig: Figure, path: str | Path | None) -> Figure:
    """Saves `fig` (Agg, 120 dpi) when a path is given; returns it for notebooks."""
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def selector_scatter(
    xy: np.ndarray,
    selector: np.ndarray,
    selector_names: Sequence[str],
    path: str | Path | None = None,
    title: str | None = None,
) -> Figure:
    """Top-down points coloured by the selector in use there (e.g. the door env's base x, y over
    100 episodes). `xy` `[..., 2]` and `selector` `[...]` (−1 entries are left out)."""
    xy = np.asarray(xy).reshape(-1, 2)
    selector = np.asarray(selector).reshape(-1)
    fig = Figure(figsize=(4.5, 4), layout="constrained")
    ax = fig.add_subplot()
    for e, name in enumerate(selector_names):
        points = xy[selector == e]
        color = SELECTOR_COLORS[e % len(SELECTOR_COLORS)]
        ax.scatter(points[:, 0], points[:, 1], s=4, color=color, label=name, gid=f"selector{e}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8, markerscale=3)
    if title:
        ax.set_title(title, fontsize=9)
    return save(fig, path)
