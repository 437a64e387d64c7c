"""What every env's figures share: the selector colours and saving without pyplot."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

SELECTOR_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")


def save(fig: Figure, path: str | Path | None) -> Figure:
    """Saves `fig` (Agg, 120 dpi) when a path is given; returns it for notebooks."""
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
