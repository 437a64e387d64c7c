"""Seed aggregates: the interquartile mean and its percentile bootstrap interval."""

import numpy as np
from scipy import stats

from hrl4in_jax.eval.aggregates import bootstrap_interval, iqm, iqm_and_interval


def test_iqm_of_seven_seeds_is_the_mean_of_the_middle_five():
    x = np.array([0.0, 1.0, 1.0, 0.9, 0.2, 1.0, 0.95])
    np.testing.assert_allclose(iqm(x), np.mean(np.sort(x)[1:6]))
    np.testing.assert_allclose(iqm(np.arange(8.0)), np.mean([2, 3, 4, 5]))
    assert np.isnan(iqm(np.array([])))


def test_bootstrap_interval_agrees_with_scipy_and_stays_in_range():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(0.9, 1.0, 5), [0.0, 0.05]])  # bimodal success over 7 seeds
    lo, hi = bootstrap_interval(x, reps=20000)
    ref = stats.bootstrap(
        (x,),
        lambda s, axis: stats.trim_mean(s, 0.25, axis=axis),
        method="percentile",
        n_resamples=20000,
        random_state=1,
    ).confidence_interval
    np.testing.assert_allclose([lo, hi], [ref.low, ref.high], atol=0.03)
    assert x.min() <= lo <= iqm(x) <= hi <= x.max() <= 1.0


def test_bootstrap_is_stratified_by_task_and_drops_nans():
    a, b = np.array([0.0, 0.0, 0.0, np.nan]), np.array([1.0, 1.0, 1.0, 1.0])
    lo, hi = bootstrap_interval(np.stack([a, b]), statistic=lambda s, axis: np.mean(s, axis))
    # each task keeps its own seed count (3 finite and 4): the mean is always 4/7
    np.testing.assert_allclose([lo, hi], [4 / 7, 4 / 7])
    assert np.isnan(bootstrap_interval(np.array([np.nan, np.nan]))[0])


def test_curve_rows_give_iqm_and_interval_with_nan_where_no_seed_has_a_value():
    values = np.array([[1.0, 1.0, 1.0], [0.5, np.nan, 0.5], [np.nan, np.nan, np.nan]])
    centre, low, high = iqm_and_interval(values)
    np.testing.assert_allclose(centre[:2], [1.0, 0.5])
    np.testing.assert_allclose([low[0], high[0], low[1], high[1]], [1.0, 1.0, 0.5, 0.5])
    assert np.isnan(centre[2]) and np.isnan(low[2])
