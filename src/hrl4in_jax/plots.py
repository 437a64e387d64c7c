"""The figures people look at: learning curves, embodiment usage, trajectories with subgoals.

All figures are `matplotlib.figure.Figure`s built without pyplot (no display needed; saving uses
the Agg renderer), returned for notebooks and also saved to `path` when one is given.
- `learning_curves`: success and return against env steps from `metrics.jsonl`, the mean over
  seeds with a 95 % t-interval band; several runs on one figure for method comparison.
- `selector_heatmap`: toy, one panel per selector, the probability of using it in each cell.
- `toy_trajectory` / `toy_trajectory_phases`: a toy episode with the subgoals of its options,
  whole or split where the selector changes (the paper's three-phase figure).
- `selector_scatter`: top-down points coloured by selector (the door env's base positions).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from scipy import stats

from hrl4in_jax.envs.toy import layout, make_state
from hrl4in_jax.envs.toy.render import draw
from hrl4in_jax.run.metrics_log import read_records

SELECTOR_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")
TOY_FIELDS = ("row", "col", "orientation", "door", "target_row", "target_col", "step_count")


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def seed_curves(run_dir: str | Path, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """`(env_steps [K], values [K, seeds])` of one metric in a run's `metrics.jsonl` (NaN where a
    seed has no value, e.g. no finished episode in that chunk)."""
    records = [r for r in read_records(Path(run_dir) / "metrics.jsonl") if metric in r]
    steps = np.array([r["env_steps"] for r in records], np.float64)
    values = np.array(
        [[np.nan if v is None else v for v in np.atleast_1d(r[metric])] for r in records],
        np.float64,
    ).reshape(len(records), -1)
    return steps, values


def mean_and_band(values: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Per row: the mean over seeds and the half-width of its t-interval (0 with one seed).

    # values [K, seeds] -> ([K], [K])
    """
    finite = np.isfinite(values)
    n = finite.sum(axis=1)
    mean = np.where(n > 0, np.where(finite, values, 0.0).sum(axis=1) / np.maximum(n, 1), np.nan)
    squares = np.where(finite, (values - mean[:, None]) ** 2, 0.0).sum(axis=1)
    sd = np.sqrt(squares / np.maximum(n - 1, 1))
    quantile = stats.t.ppf(0.5 + level / 2, np.maximum(n - 1, 1))
    half = np.where(n > 1, quantile * sd / np.sqrt(np.maximum(n, 1)), 0.0)
    return mean, half


def learning_curves(
    runs: Mapping[str, str | Path],
    metrics: Sequence[str] = ("success", "episode_return"),
    path: str | Path | None = None,
) -> Figure:
    """One panel per metric, one line (mean over seeds, 95 % band) per labelled run folder."""
    fig = Figure(figsize=(4.5 * len(metrics), 3.4), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    for ax, metric in zip(axes, metrics, strict=True):
        for i, (label, run_dir) in enumerate(runs.items()):
            steps, values = seed_curves(run_dir, metric)
            mean, half = mean_and_band(values)
            color = SELECTOR_COLORS[i % len(SELECTOR_COLORS)]
            seeds = values.shape[1]
            ax.plot(
                steps, mean, "-o", ms=2, color=color, label=f"{label} ({seeds} seeds)", gid="curve"
            )
            ax.fill_between(steps, mean - half, mean + half, color=color, alpha=0.25, lw=0)
        ax.set_xlabel("env steps per seed")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def selector_heatmap(
    usage: np.ndarray,
    selector_names: Sequence[str],
    path: str | Path | None = None,
    title: str | None = None,
) -> Figure:
    """Toy: one panel per selector, the probability of using it in each cell (`usage` from
    `eval.selector_usage_by_cell`, [E, 11, 11]); walls dark, unvisited cells blank."""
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
    return _save(fig, path)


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
    return _save(fig, path)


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
    return _save(fig, path)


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
    return _save(fig, path)
