"""Door env fixtures: one env and its jitted reset/step, compiled once per test session.

MJX compiles slowly on CPU (~30 s per function), so every door test reuses these. The shared
env has no depth image (its tests call `observations.depth_image` directly), to keep compiles short.
"""

import pytest

from hrl4in_jax.envs import registry
from hrl4in_jax.envs.door import DoorEnv, ScriptedExpert


@pytest.fixture(scope="session")
def door_env() -> DoorEnv:
    return DoorEnv(depth_resolution=None)


@pytest.fixture(scope="session")
def door_physics(door_env):
    return registry.jit("door", door_env.physics)


@pytest.fixture(scope="session")
def door_step(door_env, door_physics):
    """`DoorEnv.step` as its two jitted halves, so that the physics compiles once for both."""
    finish = registry.jit("door", door_env.finish_step)
    return lambda state, action: finish(state, *door_physics(state, action))


@pytest.fixture(scope="session")
def door_reset_to(door_env):
    return registry.jit("door", door_env.reset_to)


@pytest.fixture(scope="session")
def door_expert(door_env) -> ScriptedExpert:
    return ScriptedExpert(door_env)
