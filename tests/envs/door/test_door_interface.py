"""The HRL4IN interface: masks, subgoal space, base-frame rotation and reward, against numpy."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import interface
from hrl4in_jax.envs.door.observations import STATE_SIZE, STATE_SLICES
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.intrinsic import intrinsic_reward

SPACE = interface.SUBGOAL_SPACE


def test_masks_and_scales():
    np.testing.assert_array_equal(
        interface.ACTION_MASKS[interface.BASE_ONLY], [1, 1, 0, 0, 0, 0, 0]
    )
    assert interface.ACTION_MASKS[interface.BASE_ARM].sum() == 7
    np.testing.assert_array_equal(interface.SUBGOAL_MASKS, [[1, 1, 0], [1, 1, 1]])
    assert np.isclose(interface.SUBGOAL_TOLERANCE * C.POSITION_SCALE_M, 0.05)
    assert STATE_SLICES["ee_xyz"] == slice(0, 3)  # the subgoal space leads the state vector


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_to_base_frame_matches_a_yaw_rotation(yaw):
    state = np.zeros(STATE_SIZE, np.float32)
    state[STATE_SLICES["base_rpy"]] = [0.0, 0.0, yaw / np.pi]
    rel = np.array([0.3, -0.1, 0.05], np.float32)
    c, s = np.cos(yaw), np.sin(yaw)
    expected = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]])
    got = interface.to_base_frame(jnp.asarray(rel), jnp.asarray(state))
    np.testing.assert_allclose(np.asarray(got), expected, atol=1e-6)
    np.testing.assert_allclose(np.asarray(interface.achieved_subgoal(jnp.asarray(state))), 0.0)


def _rotation_np(roll, pitch, yaw):
    """World-from-base rotation Rz(yaw) Ry(pitch) Rx(roll), built from the three axis rotations."""
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _state(ee_m, rpy_rad):
    """A hand-built state vector `[S]` with the ee at `ee_m` (m) and the base at `rpy_rad`."""
    state = np.zeros(STATE_SIZE, np.float32)
    state[STATE_SLICES["ee_xyz"]] = np.asarray(ee_m) / C.POSITION_SCALE_M
    state[STATE_SLICES["base_rpy"]] = np.asarray(rpy_rad) / np.pi
    return state


def test_subgoal_space_numbers():
    assert SPACE.selector_names == ("base-only", "base+arm") and SPACE.num_selectors == 2
    np.testing.assert_array_equal(SPACE.energy, [1, 2])
    assert SPACE.dim == 3 and SPACE.potential is None
    assert SPACE.distance_scale == C.POSITION_SCALE_M
    np.testing.assert_allclose(
        np.asarray(SPACE.half_range) * C.POSITION_SCALE_M, [5.92, 5.92, 1.67], atol=1e-9
    )
    assert SPACE.defaults.option_len == 50
    np.testing.assert_allclose(
        np.asarray(SPACE.defaults.subgoal_init_std) * C.POSITION_SCALE_M, [0.6, 0.6, 0.1], rtol=1e-6
    )
    np.testing.assert_allclose(
        np.asarray(SPACE.defaults.subgoal_min_std) * C.POSITION_SCALE_M, [0.05] * 3, rtol=1e-6
    )


def test_arm_geometry_constants_match_the_model(door_env):
    """ARM_REACH_M and SHOULDER_HEIGHT_M (which set the z half-range) bound the MJCF's ee."""
    model, ids = door_env.model, door_env.ids
    data = mujoco.MjData(model)
    low, high = model.jnt_range[[model.joint(n).id for n in C.ARM_JOINTS]].T
    rng = np.random.default_rng(0)
    shoulder = model.body("arm_link1").pos  # in the base frame; the base sits at the origin
    reach, top = 0.0, 0.0
    for q in rng.uniform(low, high, size=(5000, len(C.ARM_JOINTS))):
        data.qpos[ids.arm_qpos] = q
        mujoco.mj_kinematics(model, data)
        ee = data.site_xpos[ids.ee_site]
        reach, top = max(reach, np.linalg.norm(ee - shoulder)), max(top, ee[2])
    assert shoulder[2] == pytest.approx(C.SHOULDER_HEIGHT_M)
    assert C.ARM_REACH_M - 0.01 < reach <= C.ARM_REACH_M + 1e-6
    assert C.SHOULDER_HEIGHT_M + C.ARM_REACH_M - 0.02 < top <= C.SUBGOAL_HALF_RANGE_M[2] + 1e-6


def test_relative_subgoal_later_in_the_option_is_the_base_frame_difference():
    """x* = x_t' + g ⊙ m at the option start; at step t the LL sees R(rpy_t)ᵀ (x* − x_t)."""
    start = np.stack(
        [_state([-2.0, 0.3, 0.6], [0.0, 0.0, 0.4]), _state([1.0, -1.0, 0.9], [0.1, -0.05, 2.0])]
    )
    later_rpy = [[0.02, -0.03, 1.1], [-0.08, 0.06, -2.8]]
    later = np.stack(
        [_state([-1.6, 0.5, 0.7], later_rpy[0]), _state([0.4, -0.7, 1.1], later_rpy[1])]
    )
    g = np.array([[0.2, -0.1, 0.3], [-0.15, 0.05, 0.12]], np.float32)  # [N, 3] normalised
    selector = np.array([interface.BASE_ONLY, interface.BASE_ARM])
    opt = opts.start(
        SPACE,
        opts.no_options(2, 3),
        SPACE.achieved({"state": jnp.asarray(start)}),
        jnp.asarray(g),
        jnp.asarray(selector),
    )
    target = start[:, :3] + g * interface.SUBGOAL_MASKS[selector]  # [N, 3] x*
    np.testing.assert_allclose(np.asarray(opt.subgoal_abs), target, atol=1e-6)
    got = np.asarray(SPACE.relative(opt.subgoal_abs, {"state": jnp.asarray(later)}))  # [N, 3]
    for i in range(2):
        expected = _rotation_np(*later_rpy[i]).T @ (target[i] - later[i, :3])
        np.testing.assert_allclose(got[i], expected, atol=1e-6)
        one = SPACE.relative(opt.subgoal_abs[i], {"state": jnp.asarray(later[i])})  # unbatched [S]
        np.testing.assert_allclose(np.asarray(one), expected, atol=1e-6)
    # More leading axes: [2, N, 3] targets against [2, N, S] states.
    stacked = SPACE.relative(
        jnp.stack([opt.subgoal_abs] * 2), {"state": jnp.asarray(np.stack([later] * 2))}
    )
    np.testing.assert_allclose(np.asarray(stacked), np.stack([got] * 2), atol=1e-6)


@pytest.mark.parametrize(
    ("offset_m", "selector", "expected"),
    [
        ([0.049, 0.0, 0.0], interface.BASE_ONLY, True),
        ([0.051, 0.0, 0.0], interface.BASE_ONLY, False),
        ([0.0, 0.049, 1.0], interface.BASE_ONLY, True),  # base-only ignores z
        ([0.0, 0.0, 0.049], interface.BASE_ARM, True),
        ([0.0, 0.0, 0.051], interface.BASE_ARM, False),
        ([0.0, 0.036, 0.036], interface.BASE_ARM, False),  # each part < 0.05, Euclidean 0.051
        ([0.0346, 0.0346, 0.0], interface.BASE_ARM, True),  # Euclidean 0.0489
    ],
)
def test_reached_is_a_masked_euclidean_distance_under_5_cm(offset_m, selector, expected):
    x = np.array([-2.0, 0.5, 0.7]) / C.POSITION_SCALE_M
    target = x + np.asarray(offset_m) / C.POSITION_SCALE_M
    mask = jnp.asarray(interface.SUBGOAL_MASKS[selector])
    got = SPACE.reached(jnp.asarray(target, jnp.float32), jnp.asarray(x, jnp.float32), mask)
    assert bool(got) is expected


@pytest.mark.parametrize("selector", [interface.BASE_ONLY, interface.BASE_ARM])
def test_paper_intrinsic_reward_is_in_metres(selector):
    """30·(D_t − D_{t+1}) with D the masked distance in metres; base-only ignores the z move."""
    target_m = np.array([1.0, 0.0, 1.0])
    x_m, x_next_m = np.array([0.0, 0.0, 0.6]), np.array([0.2, 0.0, 0.9])
    mask = interface.SUBGOAL_MASKS[selector]
    d_now = np.linalg.norm((target_m - x_m) * mask)
    d_next = np.linalg.norm((target_m - x_next_m) * mask)
    r = intrinsic_reward(
        SPACE,
        "paper",
        jnp.asarray(target_m / C.POSITION_SCALE_M, jnp.float32),
        jnp.asarray(x_m / C.POSITION_SCALE_M, jnp.float32),
        jnp.asarray(x_next_m / C.POSITION_SCALE_M, jnp.float32),
        jnp.asarray(mask),
        30.0,
    )
    np.testing.assert_allclose(float(r), 30.0 * (d_now - d_next), rtol=1e-5)


def test_mask_action_zeros_the_arm_for_base_only():
    action = jnp.asarray(np.random.default_rng(1).uniform(-1, 1, size=(4, 7)), jnp.float32)
    masked = np.asarray(
        SPACE.mask_action(action, jnp.asarray(SPACE.action_masks[interface.BASE_ONLY]))
    )
    np.testing.assert_array_equal(masked[:, 2:], 0.0)
    np.testing.assert_array_equal(masked[:, :2], np.asarray(action)[:, :2])
    full = SPACE.mask_action(action, jnp.asarray(SPACE.action_masks[interface.BASE_ARM]))
    np.testing.assert_array_equal(np.asarray(full), np.asarray(action))


def test_base_only_commands_reach_the_physics_as_zero_arm_commands(
    door_env, door_reset_to, door_step
):
    """Masked random commands: the arm servos get 0 and the arm holds still while the base moves."""
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(0))
    arm_home = np.asarray(state.env_state.data.qpos[door_env.ids.arm_qpos])
    base_start = np.asarray(state.env_state.data.qpos[door_env.ids.base_qpos])
    mask = jnp.asarray(SPACE.action_masks[interface.BASE_ONLY])
    for key in jax.random.split(jax.random.PRNGKey(1), 5):
        action = jax.random.uniform(key, (7,), minval=-1.0, maxval=1.0)
        state = door_step(state, SPACE.mask_action(action, mask))
        d = state.env_state.data
        np.testing.assert_array_equal(np.asarray(d.ctrl[door_env.ids.arm_act]), 0.0)
        # The servos hold the arm against the base's jolts: under the energy-counting speed.
        arm_speed = np.abs(np.asarray(d.qvel[door_env.ids.arm_qvel])) / np.asarray(C.ARM_MAX_RAD_S)
        assert np.all(arm_speed < C.ENERGY_THRESHOLD)
    np.testing.assert_allclose(np.asarray(d.qpos[door_env.ids.arm_qpos]), arm_home, atol=1e-2)
    assert np.linalg.norm(np.asarray(d.qpos[door_env.ids.base_qpos]) - base_start) > 1e-2
