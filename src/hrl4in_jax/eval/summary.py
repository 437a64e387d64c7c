"""From per-episode records to the numbers people compare: rates, intervals, ratios, usage.

Conventions (one seed's records, leaves `[N, ...]`, numpy):
- `success_ci95`: the Wilson score interval of the success rate (sensible at 0 % and 100 %).
- `length_ratio` (toy, all starts): over the successful episodes, the sum of their lengths over
  the sum of the BFS-optimal lengths of the same starts (a ratio of means, as the paper's
  "19.2 steps, 1.26× the 15.23 optimum"); NaN when none succeeded.
- `energy_saving` = 1 − Σ energy / (2 · Σ length) over all episodes: step-weighted, like the
  training metric; 0 for a policy that always uses the whole body.
- `option_length` = Σ length / Σ options and `subgoal_success` = Σ reached / Σ options: means
  over options; NaN for flat policies, which have none.
- `selector_usage`: the fraction of all steps taken under each selector.
- `time_to/<name>` for each of `stages` (from the `first/<name>` records): the mean step count at
  which the metric first became true, over the episodes where it did, and `reached/<name>` the
  share of those episodes; in the order of `stages` (the task's).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hrl4in_jax.binomial import wilson_interval

FULL_BODY_ENERGY = 2.0  # the paper's symbolic energy of a step with base and arm


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0 else math.nan


def summarize(
    records: dict[str, np.ndarray],
    selector_names: tuple[str, ...],
    optimal_length: np.ndarray | None = None,
    stages: tuple[str, ...] = (),
) -> dict[str, Any]:
    """The summary of one seed's episodes (see the module docstring for the conventions)."""
    success = np.asarray(records["success"], bool)
    length = np.asarray(records["length"], np.int64)
    n, k = success.size, int(success.sum())
    options = int(np.sum(records["options"]))
    steps = int(length.sum())
    selector_steps = np.asarray(records["selector_steps"]).sum(axis=0)
    summary: dict[str, Any] = {
        "episodes": n,
        "successes": k,
        "success_rate": k / n if n else math.nan,
        "success_ci95": list(wilson_interval(k, n)),
        "episode_length": float(length.mean()) if n else math.nan,
        "success_length": float(length[success].mean()) if k else math.nan,
        "episode_return": float(np.mean(records["return"])) if n else math.nan,
        "energy": float(np.mean(records["energy"])) if n else math.nan,
        "energy_saving": 1.0 - _ratio(float(np.sum(records["energy"])), FULL_BODY_ENERGY * steps),
        "options": options / n if n else math.nan,
        "option_length": _ratio(steps, options),
        "subgoal_success": _ratio(float(np.sum(records["subgoals_reached"])), options),
        "selector_usage": {
            name: _ratio(float(selector_steps[e]), steps) for e, name in enumerate(selector_names)
        },
        "unfinished": int(n - np.sum(records["finished"])),
    }
    if "sum/collision" in records:
        summary["collision_steps"] = float(np.mean(records["sum/collision"]))
    for name in stages:
        first = np.asarray(records[f"first/{name}"])
        happened = first > 0
        mean_first = float(first[happened].mean()) if happened.any() else math.nan
        summary[f"time_to/{name}"] = mean_first
        summary[f"reached/{name}"] = float(happened.mean()) if n else math.nan
    if optimal_length is not None:
        optimal = np.asarray(optimal_length, np.int64)
        summary["optimal_length"] = float(optimal.mean())
        summary["length_ratio"] = _ratio(float(length[success].sum()), optimal[success].sum())
    return summary


def seed_records(records: dict[str, np.ndarray], seed: int) -> dict[str, np.ndarray]:
    """One seed's records from records stacked over seeds (leaves `[S, N, ...]`)."""
    return {k: v[seed] for k, v in records.items()}
