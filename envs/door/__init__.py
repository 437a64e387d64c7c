"""The interactive door env: an MJCF mobile manipulator and a hinged, latched door, in MJX.

`DoorEnv` is the env; `ScriptedExpert` a jit-able state machine that solves it; `interface`
holds the HRL4IN subgoal space and masks; `constants` every name and number; `config` its typed
config. The env and the expert are imported on first use, so that reading the config does not
load MuJoCo.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "DoorEnv": "env",
    "DoorState": "env",
    "ExpertState": "expert",
    "ScriptedExpert": "expert",
}

__all__ = ["DoorEnv", "DoorState", "ExpertState", "ScriptedExpert"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
