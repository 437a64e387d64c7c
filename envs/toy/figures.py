"""The toy env's own figures: embodiment usage by cell and episodes with their subgoals.

- `selector_counts_by_cell` / `selector_usage_by_cell`: for every grid cell, the steps taken
  from it under each selector, and the probability of each selector there.
- `selector_heatmap`: one panel per selector, that probability in each cell.
- `toy_trajectory` / `toy_trajectory_phases`: an episode with the subgoals of its options,
  whole or split where the selector changes (the paper's three-phase figure).
Inputs are the evaluation records of `eval.episodes` (trajectories kept).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from hrl4in_jax.envs.figure_style import save
from hrl4in_jax.envs.toy import layout
from hrl4in_jax.envs.toy.render import draw
from hrl4in_jax.envs.toy.starts import make_state

TOY_FIELDS = ("row", "col", "orientation", "door", "target_row", "target_col", "step_count")


def selector_counts_by_cell(records: dict[str, np.ndarray], num_selectors: int = 3) -> np.ndarray:
    """Toy: for every grid cell, the number of steps taken from it under each selector.

    Needs trajectory records (`traj/row`, `traj/col`, `traj/selector`), with any leading axes
    (episodes, seeds).  # [E, 11, 11]
    """
    selector = np.asarray(records["traj/selector"])  # [..., T]
    t = selector.shape[-1]
    row = np.asarray(records["traj/row"])[..., :t].ravel()
    col = np.asarray(records["traj/col"])[..., :t].ravel()
    selector = selector.ravel()
    live = selector >= 0
    counts = np.zeros((num_selectors, layout.SIZE, layout.SIZE), np.int64)
    np.add.at(counts, (selector[live], row[live], col[live]), 1)
    return counts


def selector_usage_by_cell(records: dict[str, np.ndarray], num_selectors: int = 3) -> np.ndarray:
    """Toy: for every grid cell, the probability of each selector over the steps taken from it
    (`selector_counts_by_cell` normalised); cells never stepped from are NaN.  # [E, 11, 11]"""
    counts = selector_counts_by_cell(records, num_selectors)
    total = counts.sum(axis=0, keepdims=True)
    with np.errstate(invalid="ignore"):
        return np.where(total > 0, counts / np.maximum(total, 1), np.nan)


def selector_heatmap(
    usage: np.ndarray,
    selector_names: Sequence[str],
    path: str | Path | None = None,
    title: str | None = None,
) -> Figure:
    """Toy: one panel per selector, the probability of using it in each cell (`usage` from
    `selector_usage_by_cell`, [E, 11, 11]); walls dark, unvisited cells blank."""
    e = usage.shape[0]
    fig = Figure(figsize=(3.2 * e + 0.8, 3.4), layout="constrained")
    axes = fig.subplots(1, e, squeeze=False)[0]
    walls = np.where(layout.WALLS, 1.0, np.nan)
    image = None
    for i, ax in enumerate(axes):
        ax.imshow(walls, cmap=ListedColormap(["#4a4a4a"]), vmin=0, vmax=1)
        image = ax.imshow(usage[i], cmap="viridis", vmin=0.0, vmax=1.0, gid="usage")
        ax.plot(layout.DOOR_COL, layout.DOOR_ROW, "s", mfc="none", mec="w", ms=12)
        ax.set_title(selector_names[i], fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=list(axes), shrink=0.8, label="probability")
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path)


def _episode(records: Mapping[str, np.ndarray], episode: int) -> dict[str, np.ndarray]:
    """One toy episode's trajectory: states [L + 1], selectors, subgoals and decisions [L]."""
    length = int(records["length"][episode])
    out = {name: np.asarray(records[f"traj/{name}"][episode][: length + 1]) for name in TOY_FIELDS}
    for name in ("selector", "subgoal", "decision"):
        out[name] = np.asarray(records[f"traj/{name}"][episode][:length])
    return out


def _draw_segment(ax, ep: dict[str, np.ndarray], lo: int, hi: int) -> None:
    """States lo … hi and the subgoals set by decisions at steps lo … hi − 1."""
    states = make_state(**{name: ep[name][lo : hi + 1] for name in TOY_FIELDS})
    decided = np.flatnonzero(ep["decision"][lo:hi]) + lo
    subgoals = ep["subgoal"][decided] if decided.size and ep["subgoal"].shape[-1] else None
    draw(ax, states, subgoals)


def toy_trajectory(
    records: Mapping[str, np.ndarray],
    episode: int,
    path: str | Path | None = None,
    title: str | None = None,
) -> Figure:
    """One toy episode (trajectory records, see `eval.episodes`) with all its subgoals."""
    ep = _episode(records, episode)
    fig = Figure(figsize=(4, 4), layout="constrained")
    ax = fig.add_subplot()
    _draw_segment(ax, ep, 0, len(ep["selector"]))
    ax.set_title(title or f"episode {episode}: {len(ep['selector'])} steps", fontsize=9)
    return save(fig, path)


def selector_phases(selector: np.ndarray, max_phases: int) -> list[tuple[int, int]]:
    """`(first step, end step)` of the runs of equal selector; runs past `max_phases` − 1 are
    merged into the last phase."""
    change = np.flatnonzero(np.diff(selector)) + 1
    bounds = [0, *change.tolist(), len(selector)]
    phases = list(zip(bounds[:-1], bounds[1:], strict=True))
    if len(phases) > max_phases:
        phases = phases[: max_phases - 1] + [(phases[max_phases - 1][0], phases[-1][1])]
    return phases


def toy_trajectory_phases(
    records: Mapping[str, np.ndarray],
    episode: int,
    selector_names: Sequence[str],
    path: str | Path | None = None,
    max_phases: int = 3,
) -> Figure:
    """A toy episode split where the selector changes, one panel per phase with its subgoals
    (e.g. base-only to the door, base+arm to open it, base-only to the goal)."""
    ep = _episode(records, episode)
    phases = selector_phases(ep["selector"], max_phases)
    fig = Figure(figsize=(3.2 * len(phases), 3.4), layout="constrained")
    axes = fig.subplots(1, len(phases), squeeze=False)[0]
    for ax, (lo, hi) in zip(axes, phases, strict=True):
        _draw_segment(ax, ep, lo, hi)
        names = sorted({selector_names[s] for s in ep["selector"][lo:hi]})
        ax.set_title(f"steps {lo}–{hi}: {', '.join(names)}", fontsize=9)
    return save(fig, path)
