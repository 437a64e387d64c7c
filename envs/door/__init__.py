"""The interactive door env: an MJCF mobile manipulator and a hinged, latched door, in MJX.

`DoorEnv` is the env; `ScriptedExpert` a jit-able state machine that solves it; `interface`
holds the HRL4IN subgoal space and masks; `constants` every name and number.
"""

from hrl4in_jax.envs.door.env import DoorEnv, DoorState
from hrl4in_jax.envs.door.expert import ExpertState, ScriptedExpert

__all__ = ["DoorEnv", "DoorState", "ExpertState", "ScriptedExpert"]
