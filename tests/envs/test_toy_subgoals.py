"""The ToyEnv's subgoal geometry on hand-built cases: rotation, wrap, rounding, masks."""

import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.toy import ToyEnv, make_state, subgoals

ENV = ToyEnv()


def _sensor(row, col, o, door=1):
    return np.asarray(ENV.observe(make_state(row, col, o, 1, 6, door))["sensor"])


def test_relative_subgoal_is_in_the_agent_frame():
    east = _sensor(5, 3, 0)
    # One cell east of an east-facing agent is straight ahead.
    rel = subgoals.relative(jnp.asarray(_sensor(5, 4, 0)), jnp.asarray(east))
    np.testing.assert_allclose(rel, [0.2, 0.0, 0.0, 0.0], atol=1e-6)
    # One cell north of a north-facing agent is straight ahead; one cell west is to its left.
    north = _sensor(5, 3, 1)
    np.testing.assert_allclose(
        subgoals.relative(jnp.asarray(_sensor(4, 3, 1)), jnp.asarray(north)),
        [0.2, 0, 0, 0],
        atol=1e-6,
    )
    np.testing.assert_allclose(
        subgoals.relative(jnp.asarray(_sensor(5, 2, 1)), jnp.asarray(north)),
        [0, 0.2, 0, 0],
        atol=1e-6,
    )


def test_heading_difference_wraps_to_unit_interval():
    west = _sensor(5, 3, 2)  # heading −0.9999968
    goal = west.copy()
    goal[2] = 0.99
    diff = subgoals.difference(jnp.asarray(goal), jnp.asarray(west))
    assert -1.0 <= float(diff[2]) < 1.0
    np.testing.assert_allclose(diff[2], 0.99 + 0.9999968 - 2.0, atol=1e-5)


def test_reached_rounds_to_whole_cells_turns_and_door_states():
    x = _sensor(3, 2, 1, door=2)
    both = jnp.asarray(subgoals.SUBGOAL_MASKS[subgoals.BASE_AND_ARM])
    near = x + np.array([0.09, -0.09, 0.2, 0.2], np.float32)  # rounds back to x
    assert bool(subgoals.reached(jnp.asarray(near), jnp.asarray(x), both))
    off_row = x + np.array([0.11, 0, 0, 0], np.float32)
    assert not bool(subgoals.reached(jnp.asarray(off_row), jnp.asarray(x), both))
    # A door mismatch counts only where the door component is masked in.
    off_door = x + np.array([0, 0, 0, 1.0], np.float32)
    base = jnp.asarray(subgoals.SUBGOAL_MASKS[subgoals.BASE_ONLY])
    assert bool(subgoals.reached(jnp.asarray(off_door), jnp.asarray(x), base))
    assert not bool(subgoals.reached(jnp.asarray(off_door), jnp.asarray(x), both))
    # West is reached from a target heading of ±1 (both round to orientation 2).
    west = _sensor(3, 2, 2)
    goal = west.copy()
    goal[2] = 0.98
    assert bool(subgoals.reached(jnp.asarray(goal), jnp.asarray(west), both))


def test_arm_only_at_the_door_front_is_reached_when_the_door_opens():
    arm = jnp.asarray(subgoals.SUBGOAL_MASKS[subgoals.ARM_ONLY])
    start = _sensor(5, 4, 0, door=1)
    goal = start + np.array([0.7, -0.3, 0.4, 2.0], np.float32)  # only the door part counts
    for door in range(1, 5):
        assert not bool(
            subgoals.reached(jnp.asarray(goal), jnp.asarray(_sensor(5, 4, 0, door)), arm)
        )
    assert bool(subgoals.reached(jnp.asarray(goal), jnp.asarray(_sensor(5, 4, 0, 5)), arm))


def test_original_potential_pays_for_turning_towards_the_goal_heading():
    both = jnp.asarray(subgoals.SUBGOAL_MASKS[subgoals.BASE_AND_ARM])
    goal = jnp.asarray(_sensor(5, 4, 0, door=3))
    phi = lambda x: float(subgoals.original_potential(goal, jnp.asarray(x), both))
    # Facing south (−π/2), goal east: a left turn (to east) lowers φ by cos(0) − cos(π/2) = 1.
    assert phi(_sensor(5, 4, 3, door=3)) - phi(_sensor(5, 4, 0, door=3)) == np.float32(1.0)
    # Each door state and each cell away adds one.
    assert phi(_sensor(5, 4, 0, door=1)) - phi(_sensor(5, 4, 0, door=3)) == 2.0
    assert phi(_sensor(4, 3, 0, door=3)) - phi(_sensor(5, 4, 0, door=3)) == 2.0


def test_masked_components_become_no_ops():
    action = jnp.array([3, 1])
    for e, want in [(0, [3, 0]), (1, [0, 1]), (2, [3, 1])]:
        got = subgoals.mask_action(action, jnp.asarray(subgoals.ACTION_MASKS[e]))
        np.testing.assert_array_equal(got, want)
