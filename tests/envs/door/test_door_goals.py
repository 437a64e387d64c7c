"""The door env's HAC goal space: the state without the goal, the env's success test, the box."""

import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.door import DoorEnv, rewards
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.goals import GOAL_SPACE
from hrl4in_jax.envs.door.observations import STATE_SIZE, STATE_SLICES


def _vectors(n=64, seed=0):
    return jnp.asarray(np.random.default_rng(seed).uniform(-1, 1, (n, STATE_SIZE)), jnp.float32)


def test_the_state_is_the_vector_without_its_goal_block():
    vec = _vectors()
    s = np.asarray(GOAL_SPACE.state({"state": vec}))
    goal = STATE_SLICES["goal_xy"]
    keep = np.r_[0 : goal.start, goal.stop : STATE_SIZE]
    np.testing.assert_array_equal(s, np.asarray(vec)[:, keep])
    np.testing.assert_array_equal(GOAL_SPACE.goal({"state": vec}), np.asarray(vec)[:, goal])


def test_goal_reached_is_the_env_success_test_in_normalised_units():
    rng = np.random.default_rng(1)
    base_m = np.asarray(C.GOAL_XY) + rng.uniform(-0.8, 0.8, (200, 2))
    base_m = base_m[np.abs(np.linalg.norm(base_m - C.GOAL_XY, axis=1) - 0.5) > 1e-4]
    goal = jnp.broadcast_to(jnp.asarray(C.GOAL_XY) / C.POSITION_SCALE_M, base_m.shape)
    ours = GOAL_SPACE.goal_reached(goal, jnp.asarray(base_m / C.POSITION_SCALE_M))
    env = np.array([bool(rewards.success(jnp.asarray(b))) for b in base_m])
    np.testing.assert_array_equal(np.asarray(ours), env)


def test_subgoals_are_ee_positions_in_the_room_judged_within_5_cm():
    low = np.asarray(GOAL_SPACE.subgoal_low) * C.POSITION_SCALE_M
    high = np.asarray(GOAL_SPACE.subgoal_high) * C.POSITION_SCALE_M
    np.testing.assert_allclose(low, [-4.5, -3.0, 0.0])
    np.testing.assert_allclose(high, [4.5, 3.0, C.SHOULDER_HEIGHT_M + C.ARM_REACH_M])
    np.testing.assert_allclose(np.asarray(GOAL_SPACE.subgoal_threshold) * C.POSITION_SCALE_M, 0.05)
    vec = _vectors()
    ee = np.asarray(vec)[:, STATE_SLICES["ee_xyz"]]
    np.testing.assert_array_equal(GOAL_SPACE.achieved_subgoal({"state": vec}), ee)
    assert DoorEnv.goal_space.fget(None) is GOAL_SPACE
