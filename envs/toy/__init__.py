"""The Interactive ToyEnv: the paper's 11×11 two-room grid with a sliding door.

The env and its start helpers are imported on first use, so that reading the config (`config`)
touches no JAX device (a multi-process run must initialise `jax.distributed` first).
"""

from __future__ import annotations

import importlib

_LAZY = {
    "ShapedToyState": "rules",
    "ToyEnv": "env",
    "ToyState": "rules",
    "all_starts": "starts",
    "make_state": "starts",
    "start_from_index": "starts",
}

__all__ = ["ShapedToyState", "ToyEnv", "ToyState", "all_starts", "make_state", "start_from_index"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
