"""The toy env's registry entry: its constructor, trajectory pose and the 5184 fixed starts."""

from __future__ import annotations

import dataclasses

import jax

from hrl4in_jax.envs.core import Env, State
from hrl4in_jax.envs.registry import EnvEntry
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.envs.toy.env import ToyEnv
from hrl4in_jax.envs.toy.nearby import NearbyToyEnv
from hrl4in_jax.envs.toy.rules import ToyState
from hrl4in_jax.envs.toy.solver import optimal_steps_per_start
from hrl4in_jax.envs.toy.starts import all_starts


def make(config: ToyConfig) -> ToyEnv:
    options = (config.max_steps, config.global_map, config.shaped_reward, config.shaping_per_cell)
    if config.start_radius:
        return NearbyToyEnv(config.start_radius, *options)
    return ToyEnv(*options)


def pose(env: Env, s) -> dict[str, jax.Array]:
    """Every field of the toy's dynamics state (a few ints; not a `ShapedToyState`'s φ0)."""
    return {f.name: getattr(s, f.name) for f in dataclasses.fields(ToyState)}


def fixed_starts(env: Env, key: jax.Array) -> State:
    """Every one of the 5184 reset configurations, in start-index order."""
    starts = all_starts()
    keys = jax.random.split(key, starts.row.shape[0])
    return jax.vmap(env.unwrapped.reset_to)(starts, keys)


ENTRY = EnvEntry(
    make=make,
    pose=pose,
    fixed_starts=fixed_starts,
    optimal_lengths=optimal_steps_per_start,
    figures="hrl4in_jax.envs.toy.figures",
)
