"""The figures people look at: learning curves, embodiment usage, trajectories with subgoals.

All figures are `matplotlib.figure.Figure`s built without pyplot (no display needed; saving uses
the Agg renderer), returned for notebooks and also saved to `path` when one is given.
- `learning_curves`: success and return against env steps from `metrics.jsonl`, the mean over
  seeds with a 95 % t-interval band; several runs on one figure for method comparison.
- `selector_scatter` (from `envs.figure_style`): top-down points coloured by selector.
- `env_figures(name)`: the module with an env's own figures (the toy's heatmap and trajectory
  phases, the door's layout scatter and phase figure), from the env registry.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["env_figures", "learning_curves", "mean_and_band", "seed_curves", "selector_scatter"]

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from hrl4in_jax.envs import registry
from hrl4in_jax.envs.figure_style import SELECTOR_COLORS, save, selector_scatter
from hrl4in_jax.run.metrics_log import read_records


def env_figures(env_name: str) -> Any:
    """The module holding env `env_name`'s own figures (see its registry entry)."""
    return registry.entry(env_name).figure_module()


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
    return save(fig, path)
