"""The point env: a point in the square [-1, 1]² steered by velocity commands to a random goal.

A tiny continuous goal-reaching task: HAC's sanity check on CPU, so that a failure on the door is
the method's, not a bug. `PointEnv` is imported on first use (like the other envs).
"""

from __future__ import annotations

import importlib

_LAZY = {"PointEnv": "env", "PointState": "env"}

__all__ = ["PointEnv", "PointState"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
