"""The Interactive ToyEnv: the paper's 11×11 two-room grid with a sliding door."""

from hrl4in_jax.envs.toy.env import ToyEnv
from hrl4in_jax.envs.toy.rules import ToyState
from hrl4in_jax.envs.toy.starts import all_starts, make_state, start_from_index

__all__ = ["ToyEnv", "ToyState", "all_starts", "make_state", "start_from_index"]
