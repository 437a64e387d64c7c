"""DoorEnv against CPU MuJoCo, jit/vmap consistency, latch and grasp, guards and bounds."""

import chex
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from hrl4in_jax.envs import registry
from hrl4in_jax.envs.door import DoorEnv, observations
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import expert as expert_lib

STEPS_VS_CPU = 300
QPOS_TOL = 2e-3  # m / rad over 300 env steps (1200 physics steps), float32 MJX vs float64 C


def _smooth_actions(n):
    """Bounded, slowly varying commands that keep the robot in the open start room."""
    t = np.arange(n)[:, None] * 0.1
    phase = np.arange(7)[None, :]
    actions = 0.5 * np.sin(0.7 * t + phase)
    actions[:, 2:] *= 0.6
    return actions.astype(np.float32)


def _cpu_step(model, data, action, ids):
    """Independent reference: differential drive in numpy, then the C library's mj_step."""
    wheel = action[:2] * C.WHEEL_MAX_RAD_S
    forward = C.WHEEL_RADIUS_M * (wheel[0] + wheel[1]) / 2.0
    yaw_rate = C.WHEEL_RADIUS_M * (wheel[1] - wheel[0]) / C.AXLE_TRACK_M
    for _ in range(4):
        yaw = data.qpos[ids.base_qpos[2]]
        data.ctrl[ids.base_act] = [forward * np.cos(yaw), forward * np.sin(yaw), yaw_rate]
        data.ctrl[ids.arm_act] = action[2:] * np.asarray(C.ARM_MAX_RAD_S)
        mujoco.mj_step(model, data)


def test_mjx_matches_cpu_mujoco(door_env, door_reset_to, door_step):
    ids, model = door_env.ids, door_env.model
    state = door_reset_to(jnp.float32(0.4), jax.random.PRNGKey(0))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, ids.home_key)
    data.qpos[:] = np.asarray(state.env_state.data.qpos)
    worst = 0.0
    for action in _smooth_actions(STEPS_VS_CPU):
        state = door_step(state, jnp.asarray(action))
        _cpu_step(model, data, action, ids)
        worst = max(worst, float(np.max(np.abs(np.asarray(state.env_state.data.qpos) - data.qpos))))
    print(f"max |qpos_mjx - qpos_cpu| over {STEPS_VS_CPU} steps: {worst:.2e}")
    assert worst < QPOS_TOL, worst
    moved = np.linalg.norm(data.qpos[ids.base_qpos[:2]] - np.asarray(C.START_XY))
    assert moved > 0.1  # the comparison exercised real motion


def test_finish_step_without_jit_equals_the_jitted_step(
    door_env, door_reset_to, door_step, door_physics
):
    """The env's own logic run eagerly on the jitted step's physics gives the jitted result.

    (Running mjx.step itself without jit takes minutes on CPU, so only it stays compiled.)
    """
    state = door_reset_to(jnp.float32(1.0), jax.random.PRNGKey(1))
    action = jnp.asarray(_smooth_actions(1)[0])
    jitted = door_step(state, action)
    eager = door_env.finish_step(state, *door_physics(state, action))
    chex.assert_trees_all_close(
        (eager.obs, eager.metrics, eager.reward, eager.terminated, eager.env_state),
        (jitted.obs, jitted.metrics, jitted.reward, jitted.terminated, jitted.env_state),
        atol=1e-6,
    )


def test_reward_weights_weigh_the_unweighted_metrics(door_env, door_reset_to, door_physics):
    """An ablation's weights change the reward only; the metrics keep every term unweighted."""
    weights = {"success": 0.0, "progress": 5.0, "energy": -1.0, "collision": 0.0}
    ablated = DoorEnv(depth_resolution=None, model=door_env.model, reward_weights=weights)
    state = door_reset_to(jnp.float32(0.5), jax.random.PRNGKey(10))
    physics = door_physics(state, jnp.full(7, 0.8, jnp.float32))
    paper, out = door_env.finish_step(state, *physics), ablated.finish_step(state, *physics)
    chex.assert_trees_all_close(out.metrics, paper.metrics)
    terms = {name: float(out.metrics[f"reward_{name}"]) for name in weights}
    assert terms["energy"] == 2.0 and terms["progress"] != 0.0
    assert float(out.reward) == pytest.approx(sum(weights[n] * terms[n] for n in weights))
    assert float(paper.reward) == pytest.approx(2.0 * terms["progress"] - 0.002)


def test_energy_and_collision_count_every_substep(door_env, door_reset_to, door_step, door_physics):
    """Regression: energy and collision were read after the last of the 4 substeps only.

    The base starts 4 mm into the west wall, sliding away at 0.25 m/s with the shoulder turning
    at full speed, under zero commands: only the first substep sees the contact and both speeds
    fall below the energy threshold by the last. CPU MuJoCo, substep by substep, is the reference.
    """
    ids, model = door_env.ids, door_env.model
    wall, sphere = model.geom("wall_west"), model.geom("base_collision")
    x = wall.pos[0] + wall.size[0] + sphere.size[0] - 0.004
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(9))  # facing away, +x
    d = state.env_state.data
    d = d.replace(
        qpos=d.qpos.at[ids.base_qpos[0]].set(x),
        qvel=d.qvel.at[ids.base_qvel[0]].set(0.25).at[ids.arm_qvel[0]].set(C.ARM_MAX_RAD_S[0]),
    )
    state = state.replace(env_state=state.env_state.replace(data=d))

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = np.asarray(d.qpos), np.asarray(d.qvel)
    wheel, arm, collided = [], [], []
    for _ in range(door_env.substeps):  # zero commands: every servo target is 0
        mujoco.mj_step(model, data)
        collided.append(bool(np.any(data.contact.dist[: data.ncon] < 0.0)))
        vx, vy, yaw_rate = data.qvel[ids.base_qvel]
        yaw = data.qpos[ids.base_qpos[2]]
        forward, half_track = vx * np.cos(yaw) + vy * np.sin(yaw), yaw_rate * C.AXLE_TRACK_M / 2
        wheel_rad_s = np.array([forward - half_track, forward + half_track]) / C.WHEEL_RADIUS_M
        wheel.append(np.abs(wheel_rad_s) / C.WHEEL_MAX_RAD_S)
        arm.append(np.abs(data.qvel[ids.arm_qvel]) / np.asarray(C.ARM_MAX_RAD_S))
    assert collided == [True, False, False, False]
    for speeds in (wheel, arm):  # fast in the first substep, slow after the last
        assert np.max(speeds[-1]) < C.ENERGY_THRESHOLD < np.max(speeds[0])

    _, peaks = door_physics(state, jnp.zeros(7))
    np.testing.assert_allclose(peaks.wheel_speed, np.max(wheel, axis=0), atol=1e-4)
    np.testing.assert_allclose(peaks.arm_speed, np.max(arm, axis=0), atol=1e-4)
    out = door_step(state, jnp.zeros(7))
    assert bool(out.metrics["collision"]) and float(out.metrics["reward_collision"]) == 1.0
    assert float(out.metrics["reward_energy"]) == 2.0
    assert float(out.obs["state"][observations.STATE_SLICES["collision"]][0]) == 1.0


def test_vmap_equals_loop_and_random_rollouts_stay_finite(door_env, door_reset_to, door_step):
    batch, steps = 2, 40
    yaws = jnp.array([0.3, -2.0])
    keys = jax.random.split(jax.random.PRNGKey(2), batch)
    singles = [door_reset_to(yaws[i], keys[i]) for i in range(batch)]
    states = jax.tree.map(lambda *xs: np.stack(xs), *singles)
    vstep = registry.jit("door", jax.vmap(door_env.step))
    actions = np.asarray(
        jax.random.uniform(jax.random.PRNGKey(3), (steps, batch, 7), minval=-1.5, maxval=1.5)
    )
    for t in range(steps):
        states = vstep(states, actions[t])
        singles = [door_step(s, actions[t, i]) for i, s in enumerate(singles)]
        for leaf in jax.tree.leaves((states.obs, states.reward, states.metrics)):
            assert np.all(np.isfinite(np.asarray(leaf, np.float32)))
        assert door_env.observation_spec["state"].contains(states.obs["state"][0])
    for i, single in enumerate(singles):
        chex.assert_trees_all_close(
            jax.tree.map(lambda x, i=i: x[i], states.obs), single.obs, atol=1e-4, rtol=1e-4
        )


def test_long_random_rollout_stays_finite_and_in_bounds(door_env, door_reset_to, door_step):
    rng = np.random.default_rng(8)
    state = door_reset_to(jnp.float32(2.0), jax.random.PRNGKey(8))
    spec = door_env.observation_spec["state"]
    collided = 0
    for t in range(600):
        if t % 10 == 0:  # hold each random command for 1 s so the robot reaches the walls
            action = rng.uniform(-1.0, 1.0, 7).astype(np.float32)
        state = door_step(state, jnp.asarray(action))
        assert spec.contains(state.obs["state"]) and np.isfinite(float(state.reward))
        assert not bool(state.metrics["physics_nonfinite"])
        collided += bool(state.metrics["collision"])
    assert collided > 0  # the rollout did exercise contacts


def test_reset_distribution_and_specs(door_env):
    reset = registry.jit("door", door_env.reset)
    ids = door_env.ids
    states = [reset(k) for k in jax.random.split(jax.random.PRNGKey(4), 32)]
    yaws = np.array([float(st.env_state.data.qpos[ids.base_qpos[2]]) for st in states])
    assert np.all(np.abs(yaws) <= np.pi) and yaws.min() < -2.0 and yaws.max() > 2.0
    assert len(np.unique(np.round(yaws, 4))) == len(yaws)
    state = states[0]
    d = state.env_state.data
    np.testing.assert_allclose(np.asarray(d.qpos[ids.base_qpos[:2]]), C.START_XY, atol=1e-6)
    assert bool(d.eq_active[ids.latch_eq]) and not bool(d.eq_active[ids.grasp_eq])
    assert float(d.qpos[ids.door_qpos]) == 0.0
    assert door_env.observation_spec["state"].contains(state.obs["state"])
    assert not bool(state.metrics["door_open"])
    ee = np.asarray(state.obs["state"][:3]) * C.POSITION_SCALE_M
    np.testing.assert_allclose(ee, np.asarray(d.site_xpos[ids.ee_site]), atol=1e-5)


def test_bad_actions_raise_and_out_of_range_is_clipped(door_env, door_reset_to, door_step):
    with pytest.raises(ValueError, match="action"):
        door_env.validate(np.zeros(6, np.float32))
    with pytest.raises(ValueError, match=r"\[-1.0, 1.0\]"):
        door_env.validate(np.full(7, 2.0, np.float32))
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(5))
    big = door_step(state, jnp.full(7, 5.0, jnp.float32))
    one = door_step(state, jnp.ones(7))
    chex.assert_trees_all_close(big.obs, one.obs)


def test_truncation_and_non_finite_guard(door_env, door_reset_to, door_step):
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(6))
    s = state.env_state
    late = state.replace(env_state=s.replace(step_count=jnp.int32(C.MAX_EPISODE_STEPS - 1)))
    out = door_step(late, jnp.zeros(7))
    assert bool(out.truncated) and not bool(out.terminated)
    broken = state.replace(env_state=s.replace(data=s.data.replace(qvel=s.data.qvel * jnp.nan)))
    out = door_step(broken, jnp.zeros(7))
    assert bool(out.terminated) and bool(out.metrics["physics_nonfinite"])
    assert not bool(out.truncated)
    assert np.all(np.isfinite(np.asarray(out.obs["state"]))) and np.isfinite(float(out.reward))


def _run_until(expert, step, state, ex, done, max_steps):
    for _ in range(max_steps):
        if done(state, ex):
            break
        action, ex = expert(ex, state)
        state = step(state, action)
    return state, ex


def test_latch_holds_against_a_shove_and_releases_on_grasp(
    door_env, door_reset_to, door_step, door_expert
):
    ids = door_env.ids
    act = registry.jit("door", door_expert.__call__)
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(7))

    def shove(st, torque):
        d = st.env_state.data
        xfrc = d.xfrc_applied.at[ids.door_body, 5].set(torque)  # N m about the hinge axis
        return st.replace(env_state=st.env_state.replace(data=d.replace(xfrc_applied=xfrc)))

    shoved = shove(state, 150.0)
    for _ in range(10):
        shoved = door_step(shoved, jnp.zeros(7))
    assert float(shoved.metrics["door_angle"]) < 0.02  # the latch holds
    assert not bool(shoved.metrics["door_open"])

    def grasped(st, ex):
        return bool(st.metrics["grasped"])

    state, ex = _run_until(act, door_step, state, door_expert.init(), grasped, 150)
    d = state.env_state.data
    assert grasped(state, ex) and not bool(d.eq_active[ids.latch_eq])
    gap = np.linalg.norm(np.asarray(d.site_xpos[ids.ee_site] - d.site_xpos[ids.handle_site]))
    assert gap < C.GRASP_RADIUS_M

    def opened(st, ex):
        return int(ex.phase) == expert_lib.RETRACT

    state, ex = _run_until(act, door_step, state, ex, opened, 150)
    assert float(state.metrics["door_angle"]) > C.DOOR_OPEN_RAD and bool(state.metrics["door_open"])
    assert not bool(state.metrics["grasped"])  # released past 90 degrees
