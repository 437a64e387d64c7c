"""The figures people look at: learning curves, embodiment usage, trajectories with subgoals.

All figures are `matplotlib.figure.Figure`s built without pyplot (no display needed; saving uses
the Agg renderer), returned for notebooks and also saved to `path` when one is given.
- `learning_curves`: success and return against env steps from `metrics.jsonl`, the
  interquartile mean over seeds with a 95 % bootstrap band (`eval.aggregates`); several runs on
  one figure for method comparison; `curves_figure` draws such curves from arrays.
- `selector_scatter` (from `envs.figure_style`): top-down points coloured by selector.
- `env_figures(name)`: the module with an env's own figures (the toy's heatmap and trajectory
  phases, the door's layout scatter and phase figure), from the env registry.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["curves_figure", "env_figures", "learning_curves", "seed_curves", "selector_scatter"]

import numpy as np
from matplotlib.figure import Figure

from hrl4in_jax.envs import registry
from hrl4in_jax.envs.figure_style import SELECTOR_COLORS, save, selector_scatter
from hrl4in_jax.eval.aggregates import iqm_and_interval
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


def learning_curves(
    runs: Mapping[str, str | Path],
    metrics: Sequence[str] = ("success", "episode_return"),
    path: str | Path | None = None,
) -> Figure:
    """One panel per metric, one line (IQM over seeds, 95 % bootstrap band) per labelled run
    folder."""
    curves = {
        m: {label: seed_curves(run_dir, m) for label, run_dir in runs.items()} for m in metrics
    }
    return curves_figure(curves, path)


def curves_figure(
    curves: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    path: str | Path | None = None,
) -> Figure:
    """One panel per metric of `curves {metric: {label: (env_steps [K], values [K, seeds])}}`,
    one line per label: the IQM over seeds with its 95 % bootstrap band."""
    fig = Figure(figsize=(4.5 * len(curves), 3.4), layout="constrained")
    axes = fig.subplots(1, len(curves), squeeze=False)[0]
    for ax, (metric, lines) in zip(axes, curves.items(), strict=True):
        for i, (label, (steps, values)) in enumerate(lines.items()):
            centre, low, high = iqm_and_interval(values)
            color = SELECTOR_COLORS[i % len(SELECTOR_COLORS)]
            label = f"{label} (IQM of {values.shape[1]} seeds)"
            ax.plot(steps, centre, "-o", ms=2, color=color, label=label, gid="curve")
            ax.fill_between(steps, low, high, color=color, alpha=0.25, lw=0)
        ax.set_xlabel("env steps per seed")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return save(fig, path)
