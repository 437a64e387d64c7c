"""Differential-drive kinematics of the planar base: wheel speeds <-> base twist.

The base is a slide-x / slide-y / hinge-yaw body; these maps turn the two wheel-velocity
commands into world-frame velocity-servo targets (lateral speed 0: the base cannot slide
sideways) and recover wheel speeds and torques from the base's motion for observations and the
energy term.
"""

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.door import constants as C


def base_twist(wheel_rad_s: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Forward speed (m/s) and yaw rate (rad/s) from (left, right) wheel speeds (rad/s)."""
    left, right = wheel_rad_s[..., 0], wheel_rad_s[..., 1]
    forward = C.WHEEL_RADIUS_M * (left + right) / 2.0
    yaw_rate = C.WHEEL_RADIUS_M * (right - left) / C.AXLE_TRACK_M
    return forward, yaw_rate


def servo_targets(wheel_rad_s: jax.Array, yaw: jax.Array) -> jax.Array:
    """Velocity targets for the (base_x, base_y, base_yaw) servos, world frame."""
    forward, yaw_rate = base_twist(wheel_rad_s)
    return jnp.stack([forward * jnp.cos(yaw), forward * jnp.sin(yaw), yaw_rate], axis=-1)


def wheels_from_twist(forward: jax.Array, yaw_rate: jax.Array) -> jax.Array:
    """(left, right) wheel speeds (rad/s) that roll without slip at a base twist."""
    half_track_rate = yaw_rate * C.AXLE_TRACK_M / 2.0
    return jnp.stack([forward - half_track_rate, forward + half_track_rate], axis=-1) / (
        C.WHEEL_RADIUS_M
    )


def wheel_speeds(qvel_base: jax.Array, yaw: jax.Array) -> jax.Array:
    """(left, right) wheel speeds (rad/s) at the base's current world-frame velocity."""
    forward = qvel_base[..., 0] * jnp.cos(yaw) + qvel_base[..., 1] * jnp.sin(yaw)
    return wheels_from_twist(forward, qvel_base[..., 2])


def wheel_torques(base_force: jax.Array, yaw: jax.Array) -> jax.Array:
    """(left, right) wheel torques (N m) equivalent to the servos' (fx, fy, torque_z)."""
    forward = base_force[..., 0] * jnp.cos(yaw) + base_force[..., 1] * jnp.sin(yaw)
    turn = base_force[..., 2] / C.AXLE_TRACK_M
    return C.WHEEL_RADIUS_M * jnp.stack([forward / 2.0 - turn, forward / 2.0 + turn], axis=-1)
