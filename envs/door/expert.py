"""A scripted expert for the door task: a jit-able state machine over the robot's state.

Phases: drive to a pre-grasp pose beside the door (base only), turn to face it, reach the
handle with the arm until the grasp attaches (base + arm), pull the door open by backing the base
along a circle about the hinge while the arm holds its pose, retract the arm once the door is
open and released, then drive around the open door, through the doorway, to the goal.

The pre-grasp pose puts the hinge on the base's axle line, on its right at `PULL_RADIUS_M`, so a
backwards arc about the hinge moves robot and door together like one rigid body: a motion a
differential drive can follow. The arm's reach pose is solved once, by damped least squares on
the CPU model, when the expert is built.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from hrl4in_jax.envs.core import State
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import kinematics

PREGRASP_YAW_RAD = np.radians(38.0)
PULL_RADIUS_M = 0.96
REACH_OFFSET_M = (-0.04, 0.0, 0.0)  # the arm aims this far in front of the handle (world frame)
PULL_SPEED_M_S = 0.25
DRIVE_SPEED_M_S = 0.6
ARM_GAIN = 3.0  # 1/s, joint-space P control
TURN_GAIN = 2.0  # 1/s
MAX_TURN_RAD_S = 1.5
POSITION_TOL_M = 0.03
YAW_TOL_RAD = 0.03
ARM_TOL_RAD = 0.1
WAYPOINT_RADIUS_M = 0.3
TURN_IN_PLACE_RAD = 0.5
# Around the free edge of the open door, through the doorway, to the goal (world xy, m).
WAYPOINTS_XY = ((-1.8, -0.7), (-1.3, 0.1), (-0.4, 0.0), (0.7, 0.0), C.GOAL_XY)

APPROACH, ALIGN, REACH, PULL, RETRACT, DRIVE = range(6)


@struct.dataclass
class ExpertState:
    """The current phase and the index of the next drive waypoint."""

    phase: jax.Array
    waypoint: jax.Array


def _wrap(angle):
    return (angle + jnp.pi) % (2.0 * jnp.pi) - jnp.pi


def solve_reach(model: mujoco.MjModel, ids, base_pose, target_xyz, iters: int = 300):
    """Arm joint angles putting the end-effector at `target_xyz` with the base at `base_pose`."""
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, ids.home_key)
    d.qpos[ids.base_qpos] = base_pose
    jacp = np.zeros((3, model.nv))
    lo, hi = model.jnt_range[[model.dof_jntid[i] for i in ids.arm_qvel]].T
    for _ in range(iters):
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        err = np.asarray(target_xyz) - d.site_xpos[ids.ee_site]
        mujoco.mj_jacSite(model, d, jacp, None, ids.ee_site)
        jac = jacp[:, ids.arm_qvel]  # [3, 5]
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(3), err)
        d.qpos[ids.arm_qpos] = np.clip(d.qpos[ids.arm_qpos] + step, lo, hi)
    mujoco.mj_kinematics(model, d)
    residual = np.linalg.norm(np.asarray(target_xyz) - d.site_xpos[ids.ee_site])
    if residual > 0.01:
        raise ValueError(f"reach pose: the handle is out of reach (residual {residual:.3f} m)")
    return d.qpos[ids.arm_qpos].copy()


class ScriptedExpert:
    """`act(expert_state, qpos, grasped)` -> (action in [-1, 1]^7, next expert state)."""

    def __init__(self, env):
        self.ids = env.ids
        model = env.model
        self.hinge_xy = np.asarray(model.body_pos[self.ids.door_body][:2], np.float32)
        lateral = np.array([-np.sin(PREGRASP_YAW_RAD), np.cos(PREGRASP_YAW_RAD)])
        self.pregrasp_xy = (self.hinge_xy + PULL_RADIUS_M * lateral).astype(np.float32)
        home = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, home, self.ids.home_key)
        mujoco.mj_kinematics(model, home)
        target = home.site_xpos[self.ids.handle_site] + np.asarray(REACH_OFFSET_M)
        pose = np.array([*self.pregrasp_xy, PREGRASP_YAW_RAD])
        self.q_reach = solve_reach(model, self.ids, pose, target).astype(np.float32)
        self.q_home = home.qpos[self.ids.arm_qpos].astype(np.float32)
        self.waypoints = np.asarray(WAYPOINTS_XY, np.float32)
        self._arm_max = np.asarray(C.ARM_MAX_RAD_S, np.float32)

    def init(self) -> ExpertState:
        return ExpertState(phase=jnp.int32(APPROACH), waypoint=jnp.int32(0))

    def __call__(self, ex: ExpertState, state: State) -> tuple[jax.Array, ExpertState]:
        """The expert's action for an env `State` (one env; vmap for batches)."""
        d = state.env_state.data
        return self.act(ex, d.qpos, d.eq_active[self.ids.grasp_eq])

    def _arm_to(self, q, target):
        return jnp.clip(ARM_GAIN * (target - q) / self._arm_max, -1.0, 1.0)

    def _go_to(self, xy, yaw, target_xy):
        delta = target_xy - xy
        dist = jnp.linalg.norm(delta)
        err = _wrap(jnp.arctan2(delta[1], delta[0]) - yaw)
        turn = jnp.clip(TURN_GAIN * err, -MAX_TURN_RAD_S, MAX_TURN_RAD_S)
        speed = jnp.minimum(DRIVE_SPEED_M_S, dist) * jnp.cos(err)
        return jnp.where(jnp.abs(err) > TURN_IN_PLACE_RAD, 0.0, speed), turn, dist

    def act(self, ex: ExpertState, qpos: jax.Array, grasped: jax.Array):
        ids = self.ids
        xy, yaw = qpos[ids.base_qpos[:2]], qpos[ids.base_qpos[2]]
        q = qpos[ids.arm_qpos]
        door = qpos[ids.door_qpos]
        zero = jnp.zeros(())

        v_app, w_app, d_app = self._go_to(xy, yaw, self.pregrasp_xy)
        yaw_err = _wrap(PREGRASP_YAW_RAD - yaw)
        w_align = jnp.clip(TURN_GAIN * yaw_err, -MAX_TURN_RAD_S, MAX_TURN_RAD_S)
        radius = jnp.linalg.norm(self.hinge_xy - xy)
        target = jnp.asarray(self.waypoints)[ex.waypoint]
        v_drv, w_drv, d_drv = self._go_to(xy, yaw, target)

        phase = ex.phase
        forward = jnp.select(
            [phase == APPROACH, phase == PULL, phase == DRIVE],
            [v_app, -PULL_SPEED_M_S, v_drv],
            zero,
        )
        turn = jnp.select(
            [phase == APPROACH, phase == ALIGN, phase == PULL, phase == DRIVE],
            [w_app, w_align, PULL_SPEED_M_S / radius, w_drv],
            zero,
        )
        arm_target = jnp.where((phase == REACH) | (phase == PULL), self.q_reach, self.q_home)
        wheels = kinematics.wheels_from_twist(forward, turn) / C.WHEEL_MAX_RAD_S
        action = jnp.concatenate([jnp.clip(wheels, -1.0, 1.0), self._arm_to(q, arm_target)])

        arm_home = jnp.max(jnp.abs(q - self.q_home)) < ARM_TOL_RAD
        next_phase = jnp.select(
            [
                (phase == APPROACH) & (d_app < POSITION_TOL_M),
                (phase == ALIGN) & (jnp.abs(yaw_err) < YAW_TOL_RAD),
                (phase == REACH) & grasped,
                (phase == PULL) & ~grasped & (door > C.DOOR_OPEN_RAD),
                (phase == RETRACT) & arm_home,
            ],
            [ALIGN, REACH, PULL, RETRACT, DRIVE],
            phase,
        ).astype(jnp.int32)
        last = len(WAYPOINTS_XY) - 1
        advance = (phase == DRIVE) & (d_drv < WAYPOINT_RADIUS_M) & (ex.waypoint < last)
        waypoint = (ex.waypoint + advance).astype(jnp.int32)
        return action.astype(jnp.float32), ExpertState(phase=next_phase, waypoint=waypoint)
