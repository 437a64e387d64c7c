"""What HRL4IN needs from the door env: the subgoal space, its frame and the two masks.

The subgoal space is the end-effector xyz in the world frame, in the state vector's normalised
units (metres / `POSITION_SCALE_M`, one scale for all axes, so masked L2 distances stay
Euclidean). The low level sees the relative subgoal rotated into the base frame by the base's
roll, pitch and yaw, read from the same state vector. Embodiment selector values: 0 base-only
(wheels only; subgoal distance over xy), 1 base+arm (all 7 commands; xyz).
"""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.observations import STATE_SLICES

BASE_ONLY, BASE_ARM = 0, 1
ACTION_MASKS = np.array([[1, 1, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1, 1]], np.float32)  # [E, 7]
SUBGOAL_MASKS = np.array([[1, 1, 0], [1, 1, 1]], np.float32)  # [E, 3]
SUBGOAL_SIZE = 3
SUBGOAL_TOLERANCE = C.SUBGOAL_TOLERANCE_M / C.POSITION_SCALE_M
SUBGOAL_INIT_STD = np.asarray(C.SUBGOAL_INIT_STD_M, np.float32) / C.POSITION_SCALE_M
SUBGOAL_MIN_STD = np.asarray(C.SUBGOAL_MIN_STD_M, np.float32) / C.POSITION_SCALE_M
OPTION_LENGTH = C.OPTION_LENGTH


def achieved_subgoal(state_vec: jax.Array) -> jax.Array:
    """The end-effector xyz (normalised, world frame) of a state vector `[..., S]`."""
    return state_vec[..., STATE_SLICES["ee_xyz"]]


def _rotation(rpy: jax.Array) -> jax.Array:
    """World-from-base rotation matrix for roll, pitch, yaw (rad), z-y-x convention."""
    r, p, y = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = jnp.cos(r), jnp.sin(r), jnp.cos(p), jnp.sin(p), jnp.cos(y), jnp.sin(y)
    return jnp.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def to_base_frame(relative_world: jax.Array, state_vec: jax.Array) -> jax.Array:
    """A world-frame relative subgoal `[3]` expressed in the base frame of `state_vec` `[S]`."""
    rpy = state_vec[STATE_SLICES["base_rpy"]] * jnp.pi
    return _rotation(rpy).T @ relative_world
