"""The door env's observations: the normalised state vector and the uint8 ray-cast depth image."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import kinematics, raycast
from hrl4in_jax.envs.door.ids import DoorIds

# Name -> length of each block of the state vector, in order; EE xyz first (the subgoal space).
STATE_LAYOUT = (
    ("ee_xyz", 3),
    ("base_xy", 2),
    ("base_velocity", 2),  # forward, lateral, in the base frame
    ("base_yaw_rate", 1),
    ("base_rpy", 3),  # divided by pi
    ("base_yaw_cos_sin", 2),
    ("arm_cos_sin", 10),
    ("wheel_speed", 2),
    ("arm_speed", 5),
    ("wheel_torque", 2),
    ("arm_torque", 5),
    ("door_angle", 1),  # divided by its 120 degree limit
    ("door_cos_sin", 2),
    ("handle_xyz", 3),
    ("goal_xy", 2),
    ("collision", 1),
    ("grasped", 1),
)
STATE_SLICES = {}
_start = 0
for _name, _size in STATE_LAYOUT:
    STATE_SLICES[_name] = slice(_start, _start + _size)
    _start += _size
STATE_SIZE = _start


def base_rpy(xmat: jax.Array) -> jax.Array:
    """Roll, pitch, yaw (rad) of a body's rotation matrix (z-y-x convention)."""
    roll = jnp.arctan2(xmat[2, 1], xmat[2, 2])
    pitch = jnp.arcsin(jnp.clip(-xmat[2, 0], -1.0, 1.0))
    yaw = jnp.arctan2(xmat[1, 0], xmat[0, 0])
    return jnp.stack([roll, pitch, yaw])


def state_vector(ids: DoorIds, d: mjx.Data, collided: jax.Array, grasped: jax.Array):
    """The normalised state vector, clipped to [-1, 1] and with non-finite values zeroed."""
    yaw = d.qpos[ids.base_qpos[2]]
    base_qvel = d.qvel[ids.base_qvel]
    rot = jnp.array([[jnp.cos(yaw), jnp.sin(yaw)], [-jnp.sin(yaw), jnp.cos(yaw)]])
    arm_q = d.qpos[ids.arm_qpos]
    door = d.qpos[ids.door_qpos]
    arm_max = np.asarray(C.ARM_MAX_RAD_S)
    base_force = d.actuator_force[ids.base_act]
    blocks = [
        d.site_xpos[ids.ee_site] / C.POSITION_SCALE_M,
        d.qpos[ids.base_qpos[:2]] / C.POSITION_SCALE_M,
        rot @ base_qvel[:2] / C.BASE_MAX_SPEED_M_S,
        base_qvel[2:] / C.BASE_MAX_YAW_RATE_RAD_S,
        base_rpy(d.xmat[ids.base_body]) / jnp.pi,
        jnp.stack([jnp.cos(yaw), jnp.sin(yaw)]),
        jnp.concatenate([jnp.cos(arm_q), jnp.sin(arm_q)]),
        kinematics.wheel_speeds(base_qvel, yaw) / C.WHEEL_MAX_RAD_S,
        d.qvel[ids.arm_qvel] / arm_max,
        kinematics.wheel_torques(base_force, yaw) / C.WHEEL_MAX_TORQUE_NM,
        d.actuator_force[ids.arm_act] / np.asarray(C.ARM_MAX_TORQUE_NM),
        door[None] / C.DOOR_MAX_RAD,
        jnp.stack([jnp.cos(door), jnp.sin(door)]),
        d.site_xpos[ids.handle_site] / C.POSITION_SCALE_M,
        jnp.asarray(C.GOAL_XY) / C.POSITION_SCALE_M,
        collided.astype(jnp.float32)[None],
        grasped.astype(jnp.float32)[None],
    ]
    vec = jnp.concatenate([jnp.asarray(b, jnp.float32) for b in blocks])
    return jnp.clip(jnp.nan_to_num(vec, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)


def camera_rays(resolution: int, fovy_deg: float) -> np.ndarray:
    """Unit ray directions in the camera frame (looking along -z, y up), [H*W, 3]."""
    half = np.tan(np.radians(fovy_deg) / 2.0)
    # pixel centres, top row first
    u = (np.arange(resolution) + 0.5) / resolution * 2.0 - 1.0
    x, y = np.meshgrid(u * half, -u * half)
    rays = np.stack([x, y, -np.ones_like(x)], axis=-1).reshape(-1, 3)  # [H*W, 3]
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def depth_image(
    scene: raycast.StaticScene, d: mjx.Data, ids: DoorIds, rays_cam: np.ndarray, resolution: int
) -> jax.Array:
    """Ray-cast distances from the base camera to the walls, door and floor, as uint8.

    Distances are clipped at `DEPTH_MAX_M` and quantised to 0..`DEPTH_LEVELS` (2 cm a level), a
    quarter of float32's bytes in stored rollouts; the network scales them back to [0, 1]. Only
    the static scene's geoms (group `STATIC_GEOM_GROUP`) are hit; no hit reads as the maximum.
    """
    origin = d.cam_xpos[ids.camera]
    dirs = rays_cam @ d.cam_xmat[ids.camera].T  # [H*W, 3] world frame
    dist = raycast.ray_distances(scene, d.geom_xpos, d.geom_xmat, origin, dirs)
    dist = jnp.where(dist < 0.0, C.DEPTH_MAX_M, jnp.minimum(dist, C.DEPTH_MAX_M))
    depth = jnp.nan_to_num(dist / C.DEPTH_MAX_M, nan=1.0)
    levels = jnp.round(depth * C.DEPTH_LEVELS).astype(jnp.uint8)
    return levels.reshape(resolution, resolution, 1)
