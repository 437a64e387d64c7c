"""Option bookkeeping and intrinsic rewards on hand-built toy cases."""

import dataclasses

import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.toy import ToyEnv, make_state
from hrl4in_jax.envs.toy import subgoals as toy
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.intrinsic import intrinsic_reward, masked_distance

SPACE = toy.SUBGOAL_SPACE
ENV = ToyEnv()


def _x(row, col, o, door=1):
    return np.asarray(ENV.observe(make_state(row, col, o, 1, 6, door))["sensor"])


def _started(x, g, selector):
    opt = opts.no_options(1, 4)
    return opts.start(SPACE, opt, jnp.asarray(x)[None], jnp.asarray(g)[None], jnp.array([selector]))


def test_start_sets_the_masked_absolute_subgoal_and_keeps_running_options():
    x = _x(3, 2, 0, door=2)
    g = np.array([0.4, -0.2, 0.5, 1.0], np.float32)
    opt = _started(x, g, toy.BASE_ONLY)
    np.testing.assert_allclose(opt.subgoal_abs[0], x + g * np.array([1, 1, 1, 0]), atol=1e-6)
    assert int(opt.length[0]) == 0 and int(opt.selector[0]) == toy.BASE_ONLY
    # Without a decision the option keeps its target and selector.
    kept = opts.start(
        SPACE,
        opt.replace(need_decision=jnp.array([False])),
        jnp.asarray(_x(4, 2, 0))[None],
        jnp.zeros((1, 4)),
        jnp.array([toy.ARM_ONLY]),
    )
    np.testing.assert_array_equal(kept.subgoal_abs, opt.subgoal_abs)
    assert int(kept.selector[0]) == toy.BASE_ONLY


def test_option_ends_when_reached_after_rounding():
    x = _x(3, 2, 0)
    opt = _started(x, np.array([0.2, 0.0, 0.0, 0.0], np.float32), toy.BASE_ONLY)  # one cell south
    not_yet, ended, reached = opts.advance(SPACE, opt, jnp.asarray(x)[None], jnp.array([False]), 4)
    assert not bool(ended[0]) and not bool(reached[0]) and int(not_yet.length[0]) == 1
    _, ended, reached = opts.advance(
        SPACE, not_yet, jnp.asarray(_x(4, 2, 0))[None], jnp.array([False]), 4
    )
    assert bool(ended[0]) and bool(reached[0])


def test_option_times_out_after_t_steps_and_ends_with_the_episode():
    x = jnp.asarray(_x(3, 2, 0))[None]
    opt = _started(np.asarray(x[0]), np.array([1.0, 1.0, 0.0, 0.0], np.float32), toy.BASE_AND_ARM)
    for step in range(1, 5):
        opt, ended, reached = opts.advance(SPACE, opt, x, jnp.array([False]), 4)
        assert bool(ended[0]) == (step == 4) and not bool(reached[0])
    opt = _started(np.asarray(x[0]), np.array([1.0, 1.0, 0.0, 0.0], np.float32), toy.BASE_AND_ARM)
    _, ended, _ = opts.advance(SPACE, opt, x, jnp.array([True]), 4)
    assert bool(ended[0])


def test_ll_inputs_are_masked_by_the_selector():
    x = _x(5, 4, 0, door=1)
    opt = _started(x, np.array([0.4, 0.4, 0.5, 2.0], np.float32), toy.ARM_ONLY)
    extra = opts.ll_inputs(SPACE, opt, {"sensor": jnp.asarray(x)[None]})
    np.testing.assert_allclose(extra["subgoal"][0], [0, 0, 0, 2.0], atol=1e-6)
    np.testing.assert_array_equal(extra["subgoal_mask"][0], [0, 0, 0, 1])
    np.testing.assert_array_equal(extra["action_mask"][0], [0, 1])


def test_paper_intrinsic_reward_is_scaled_decrease_of_masked_l2():
    mask = jnp.asarray(toy.SUBGOAL_MASKS[toy.BASE_AND_ARM])
    goal = jnp.asarray(_x(5, 4, 0, door=5))
    r = intrinsic_reward(SPACE, "paper", goal, _x(5, 4, 0, 1), _x(5, 4, 0, 2), mask, 30.0)
    np.testing.assert_allclose(r, 30.0 * (2.0 - 1.5), rtol=1e-5)  # door 1→2 of 1→5 (units 0.5)
    # Arm-only ignores moving the base.
    arm = jnp.asarray(toy.SUBGOAL_MASKS[toy.ARM_ONLY])
    r = intrinsic_reward(SPACE, "paper", goal, _x(5, 3, 0, 2), _x(5, 4, 0, 2), arm, 30.0)
    np.testing.assert_allclose(r, 0.0, atol=1e-6)


def test_paper_intrinsic_reward_is_in_the_spaces_distance_units():
    """`distance_scale` multiplies D; the toy's 1.0 leaves the reward bitwise unchanged."""
    mask = jnp.asarray(toy.SUBGOAL_MASKS[toy.BASE_AND_ARM])
    goal, x, x_next = jnp.asarray(_x(5, 4, 0, door=5)), _x(3, 1, 2, 1), _x(4, 2, 0, 3)
    unscaled = 30.0 * (
        masked_distance(SPACE, goal, x, mask) - masked_distance(SPACE, goal, x_next, mask)
    )
    r = intrinsic_reward(SPACE, "paper", goal, x, x_next, mask, 30.0)
    np.testing.assert_array_equal(np.asarray(r), np.asarray(unscaled))
    scaled = dataclasses.replace(SPACE, distance_scale=4.5)
    r = intrinsic_reward(scaled, "paper", goal, x, x_next, mask, 30.0)
    np.testing.assert_allclose(r, 4.5 * unscaled, rtol=1e-6)


def test_original_intrinsic_reward_pays_turns_and_door_steps():
    mask = jnp.asarray(toy.SUBGOAL_MASKS[toy.BASE_AND_ARM])
    goal = jnp.asarray(_x(5, 4, 0, door=5))
    # Turning from south to east (towards the goal heading) pays cos(0) − cos(π/2) = 1.
    r = intrinsic_reward(SPACE, "original", goal, _x(5, 4, 3), _x(5, 4, 0), mask, 30.0)
    np.testing.assert_allclose(r, 1.0, atol=1e-6)
    # One slide-up pays one door state.
    r = intrinsic_reward(SPACE, "original", goal, _x(5, 4, 0, 3), _x(5, 4, 0, 4), mask, 30.0)
    np.testing.assert_allclose(r, 1.0, atol=1e-6)
