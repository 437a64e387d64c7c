"""Pure-functional environments on one API: the Interactive ToyEnv and the MJX door env."""

from hrl4in_jax.envs.core import Box, Env, MultiDiscrete, State, Wrapper, validate_action
from hrl4in_jax.envs.wrappers import AutoReset, EpisodeStats

__all__ = [
    "AutoReset",
    "Box",
    "Env",
    "EpisodeStats",
    "MultiDiscrete",
    "State",
    "Wrapper",
    "validate_action",
]
