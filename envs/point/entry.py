"""The point env's registry entry: its constructor and trajectory pose."""

from __future__ import annotations

import jax

from hrl4in_jax.envs.core import Env
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.envs.registry import EnvEntry


def make(config: PointConfig):
    from hrl4in_jax.envs.point.env import PointEnv

    return PointEnv(config.max_steps, config.speed, config.goal_radius)


def pose(env: Env, s) -> dict[str, jax.Array]:
    """The point's position and its goal."""
    return {"position": s.position, "goal": s.goal}


ENTRY = EnvEntry(make=make, pose=pose)
