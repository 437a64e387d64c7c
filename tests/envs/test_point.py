"""The point env against a plain-numpy model of its rules, and its HAC goal space."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig
from hrl4in_jax.envs import registry
from hrl4in_jax.envs.point import PointEnv
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.learners.env_factory import make_env


def numpy_step(position, goal, step_count, action, speed, radius, max_steps):
    """The rules, written again: move, stay in the square, succeed within the radius."""
    position = np.clip(position + speed * np.clip(action, -1, 1), -1.0, 1.0)
    success = np.linalg.norm(position - goal) < radius
    return position, float(success), success, (not success) and step_count + 1 >= max_steps


def test_steps_match_the_numpy_rules():
    env = PointEnv(max_steps=12, speed=0.3, goal_radius=0.2)
    step = jax.jit(env.step)
    rng = np.random.default_rng(0)
    for episode in range(4):
        state = env.reset(jax.random.key(episode))
        position = np.asarray(state.obs["position"])
        goal = np.asarray(state.obs["goal"])
        assert np.all(np.abs(position) <= 1) and np.all(np.abs(goal) <= 1)
        for t in range(12):
            action = rng.uniform(-1.5, 1.5, 2).astype(np.float32)
            state = step(state, jnp.asarray(action))
            position, reward, term, trunc = numpy_step(position, goal, t, action, 0.3, 0.2, 12)
            np.testing.assert_allclose(state.obs["position"], position, atol=1e-6)
            np.testing.assert_array_equal(state.obs["goal"], goal)
            assert (float(state.reward), bool(state.terminated)) == (reward, term)
            assert bool(state.truncated) == trunc and bool(state.metrics["success"]) == term
            if term or trunc:
                break


def test_a_straight_path_reaches_the_goal_and_terminates():
    env = PointEnv(speed=0.1, goal_radius=0.1)
    state = env.reset(jax.random.key(3))
    for _ in range(40):
        delta = state.obs["goal"] - state.obs["position"]
        state = env.step(state, jnp.clip(delta / 0.1, -1, 1))
        if state.terminated:
            break
    assert bool(state.terminated) and float(state.reward) == 1.0 and not state.truncated


def test_goal_space_is_the_position_without_the_goal():
    env = PointEnv()
    space = env.goal_space
    obs = jax.vmap(env.reset)(jax.random.split(jax.random.key(0), 5)).obs
    np.testing.assert_array_equal(space.state(obs), obs["position"])
    np.testing.assert_array_equal(space.goal(obs), obs["goal"])
    np.testing.assert_array_equal(space.achieved_subgoal(obs), obs["position"])
    assert space.subgoal_dim == 2 and space.subgoal_low == (-1.0, -1.0)
    near = obs["goal"] + jnp.array([0.05, 0.0])
    assert bool(jnp.all(space.goal_reached(obs["goal"], near)))
    assert not bool(jnp.any(space.goal_reached(obs["goal"], obs["goal"] + 0.2)))


def test_registered_with_its_config_section():
    env = make_env(EnvConfig(name="point", point=PointConfig(max_steps=7, speed=0.2)))
    assert type(env.unwrapped) is PointEnv and env.max_steps == 7 and env.speed == 0.2
    assert "point" in registry.ENV_NAMES


@pytest.mark.parametrize("field", ["speed", "goal_radius"])
def test_config_rejects_a_non_positive_length(field):
    with pytest.raises(ValueError, match=rf"env.point.{field}: expected a number > 0, got 0"):
        PointConfig(**{field: 0.0}).validate()
