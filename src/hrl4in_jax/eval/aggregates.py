"""Aggregates across seeds that hold up with few seeds and bimodal outcomes (rliable's method,
written small): the interquartile mean and a percentile bootstrap interval over seeds.

The IQM is the mean of the seeds left after trimming the lowest and highest quarter (rounded
down: of 7 seeds, the middle 5), rliable's `scipy.stats.trim_mean(x, 0.25)`; the interval
resamples whole seeds with replacement, stratified by task when there are several (each task
keeps its own seed count). Percentile intervals of these statistics lie inside the range of
the data, so a success band never leaves [0, 1], unlike a t-interval of the mean.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

BOOTSTRAP_REPS = 2000


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """The interquartile mean along `axis` (NaN for an empty axis)."""
    x = np.asarray(values, np.float64)
    if x.shape[axis] == 0:
        return np.full(np.delete(x.shape, axis % x.ndim), np.nan)
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_interval(
    values: np.ndarray,
    statistic=iqm,
    level: float = 0.95,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of `statistic` over seeds: `values` is `[seeds]` or
    `[tasks, seeds]` (stratified: seeds are resampled within each task, and the statistic
    taken over all resampled scores). NaNs are dropped first; (NaN, NaN) with no value."""
    x = np.asarray(values, np.float64)
    tasks = [row[np.isfinite(row)] for row in np.atleast_2d(x)]
    tasks = [t for t in tasks if t.size]
    if not tasks:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    # per task: [reps, its seeds] resampled scores, joined along the seed axis -> [reps, all]
    resampled = np.concatenate(
        [t[rng.integers(0, t.size, size=(reps, t.size))] for t in tasks], axis=1
    )
    scores = statistic(resampled, axis=-1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(scores, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def iqm_and_interval(
    values: np.ndarray, level: float = 0.95, reps: int = BOOTSTRAP_REPS, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of `values [K, seeds]` (a learning curve's points): the IQM over the finite
    seeds and its bootstrap interval, `(iqm [K], low [K], high [K])`; NaN where none is."""
    rows = np.atleast_2d(np.asarray(values, np.float64))
    centre, low, high = (np.full(rows.shape[0], np.nan) for _ in range(3))
    for k, row in enumerate(rows):
        finite = row[np.isfinite(row)]
        if finite.size:
            centre[k] = iqm(finite)
            low[k], high[k] = bootstrap_interval(finite, level=level, reps=reps, seed=seed + k)
    return centre, low, high
