"""What HRL4IN needs from the door env: the subgoal space, its frame and the two masks.

The subgoal space is the end-effector xyz in the world frame, in the state vector's normalised
units (metres / `POSITION_SCALE_M`, one scale for all axes, so masked L2 distances stay
Euclidean). The low level sees the relative subgoal rotated into the base frame by the base's
roll, pitch and yaw, read from the same state vector. Embodiment selector values: 0 base-only
(wheels only; subgoal distance over xy), 1 base+arm (all 7 commands; xyz). `SUBGOAL_SPACE`
bundles them for the two-level learner.
"""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.core import HRLDefaults, SubgoalSpace
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.observations import STATE_SLICES

BASE_ONLY, BASE_ARM = 0, 1
SELECTOR_NAMES = ("base-only", "base+arm")
ENERGY_PER_STEP = np.array([1, 2], np.float32)  # [E] paper's symbolic energy: one part, two parts
ACTION_MASKS = np.array([[1, 1, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1, 1]], np.float32)  # [E, 7]
SUBGOAL_MASKS = np.array([[1, 1, 0], [1, 1, 1]], np.float32)  # [E, 3]
SUBGOAL_SIZE = 3
SUBGOAL_TOLERANCE = C.SUBGOAL_TOLERANCE_M / C.POSITION_SCALE_M
SUBGOAL_INIT_STD = np.asarray(C.SUBGOAL_INIT_STD_M, np.float32) / C.POSITION_SCALE_M
SUBGOAL_MIN_STD = np.asarray(C.SUBGOAL_MIN_STD_M, np.float32) / C.POSITION_SCALE_M
OPTION_LENGTH = C.OPTION_LENGTH
# ±(5.92, 5.92, 1.67) m: one option's reach, not ±2 = ±9 m (authors: ±6, ±6, ±1.3 m; constants).
SUBGOAL_HALF_RANGE = tuple((np.asarray(C.SUBGOAL_HALF_RANGE_M) / C.POSITION_SCALE_M).tolist())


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


def achieved(obs: dict[str, jax.Array]) -> jax.Array:
    """Where the agent is in subgoal space: the end-effector xyz of `obs["state"]`.  # [..., 3]"""
    return achieved_subgoal(obs["state"])


def difference(subgoal_abs: jax.Array, x: jax.Array) -> jax.Array:
    """x* − x; positions need no wrapping.  # [..., 3]"""
    return subgoal_abs - x


def relative(subgoal_abs: jax.Array, obs: dict[str, jax.Array]) -> jax.Array:
    """The LL's view of the subgoal: x* − x rotated into the base frame of `obs["state"]`.

    `to_base_frame` is written for one env; `jnp.vectorize` maps it over any leading axes.
    # subgoal_abs [..., 3], obs["state"] [..., S] -> [..., 3]
    """
    state = obs["state"]
    rel_world = difference(subgoal_abs, achieved_subgoal(state))
    return jnp.vectorize(to_base_frame, signature="(3),(s)->(3)")(rel_world, state)


def reached(subgoal_abs: jax.Array, x: jax.Array, subgoal_mask: jax.Array) -> jax.Array:
    """True where the masked Euclidean distance to x* is under the 0.05 m tolerance.  # [...]"""
    return jnp.linalg.norm(difference(subgoal_abs, x) * subgoal_mask, axis=-1) < SUBGOAL_TOLERANCE


def mask_action(action: jax.Array, action_mask: jax.Array) -> jax.Array:
    """Masked velocity commands become 0 (that joint or wheel is told to hold still)."""
    return action * action_mask


SUBGOAL_SPACE = SubgoalSpace(
    dim=SUBGOAL_SIZE,
    half_range=SUBGOAL_HALF_RANGE,
    selector_names=SELECTOR_NAMES,
    action_masks=ACTION_MASKS,
    subgoal_masks=SUBGOAL_MASKS,
    energy=ENERGY_PER_STEP,
    achieved=achieved,
    difference=difference,
    relative=relative,
    reached=reached,
    mask_action=mask_action,
    # The authors' door script's std (init 0.6, 0.6, 0.1 m); the paper's table says 0.8, 0.8, 0.1.
    defaults=HRLDefaults(
        option_len=OPTION_LENGTH,
        subgoal_init_std=tuple(SUBGOAL_INIT_STD.tolist()),
        subgoal_min_std=tuple(SUBGOAL_MIN_STD.tolist()),
    ),
    potential=None,  # the door has no 'original' LL potential: only the `paper` intrinsic reward
    distance_scale=C.POSITION_SCALE_M,  # normalised units -> metres for the `paper` reward
)
