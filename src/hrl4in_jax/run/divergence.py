"""Divergence short of non-finite values: losses or parameters that grew past any sane scale.

A run with a far too large learning rate can stay finite while its policy is lost (value loss
2e11, weights 8e6, entropy 0). The runner checks each chunk's log record against two bounds, far
beyond anything a healthy run of these envs reaches, and reports the first chunk past them as a
warning line and in `summary.json`; training goes on, since the values are still numbers.
"""

from __future__ import annotations

from typing import Any

LOSS_BOUND = 1e8
"""|loss| past this (any `loss/…` metric, either level): a value error of 10⁴ on returns of
order 1–100."""
PARAM_BOUND = 1e4
"""|parameter| past this: network weights start near 1 and Adam moves each by about lr per
update."""
PARAM_METRIC = "param_max_abs"
"""The log record's per-seed largest |parameter| at the chunk's end."""


def divergence_signs(record: dict[str, Any]) -> list[str]:
    """What in a chunk's log record (per-seed lists) is past its bound, one sign per metric,
    e.g. `loss/value 2.1e+11 > 1e+08 (seeds 0, 1)`; empty for a healthy chunk."""
    signs = []
    for name, values in record.items():
        if not isinstance(values, list):
            continue
        bound = PARAM_BOUND if name == PARAM_METRIC else LOSS_BOUND if "loss/" in name else None
        past = [
            (abs(v), seed)
            for seed, v in enumerate(values)
            if bound is not None and v is not None and abs(v) > bound
        ]
        if past:
            what = "largest |parameter|" if name == PARAM_METRIC else name
            seeds = ", ".join(str(seed) for _, seed in past)
            plural = "s" if len(past) > 1 else ""
            signs.append(f"{what} {max(past)[0]:.2g} > {bound:.0e} (seed{plural} {seeds})")
    return signs


def divergence_message(update: int, signs: list[str]) -> str:
    """The warning line for the first chunk past the bounds."""
    return (
        f"the run looks diverged at update {update} ({'; '.join(signs)}); its later checkpoints "
        f"hold that policy: lower the learning rate (ppo.lr, hrl.hl.lr), or evaluate "
        f"--checkpoint best"
    )
