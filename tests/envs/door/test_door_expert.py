"""The scripted expert solves the real env from start yaws all around the circle."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs import registry

NUM_YAWS = 10
MAX_STEPS = 400


@pytest.mark.slow
def test_expert_opens_the_door_and_reaches_the_goal(
    door_env, door_reset_to, door_step, door_expert
):
    act = registry.jit("door", door_expert.__call__)
    yaws = np.linspace(-np.pi, np.pi, NUM_YAWS, endpoint=False)
    successes, max_door = [], []
    for i, yaw in enumerate(yaws):
        state = door_reset_to(jnp.float32(yaw), jax.random.PRNGKey(i))
        ex = door_expert.init()
        door = 0.0
        for _ in range(MAX_STEPS):
            action, ex = act(ex, state)
            state = door_step(state, action)
            door = max(door, float(state.metrics["door_angle"]))
            if bool(state.done):
                break
        successes.append(bool(state.metrics["success"]))
        max_door.append(door)
    assert np.mean(successes) >= 0.9, (successes, max_door)
    assert min(max_door) > np.radians(90)
