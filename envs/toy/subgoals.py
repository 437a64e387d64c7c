"""The ToyEnv's side of HRL4IN: its subgoal space, embodiment masks and subgoal geometry.

The subgoal space is the normalised `sensor` [row, col, heading, door]. Selector e picks which
parts of the embodiment act: 0 base-only, 1 arm-only, 2 base+arm.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.core import HRLDefaults, SubgoalSpace
from hrl4in_jax.envs.toy import layout

BASE_ONLY, ARM_ONLY, BASE_AND_ARM = 0, 1, 2
SELECTOR_NAMES = ("base-only", "arm-only", "base+arm")
# [3, 2]: which (base, arm) command components pass, per selector.
ACTION_MASKS = np.array([[1, 0], [0, 1], [1, 1]], dtype=np.float32)
# [3, 4]: which subgoal components (row, col, heading, door) count, per selector.
SUBGOAL_MASKS = np.array([[1, 1, 1, 0], [0, 0, 0, 1], [1, 1, 1, 1]], dtype=np.float32)
SUBGOAL_DIM = 4
SUBGOAL_HALF_RANGE = 2.0  # the HL's relative subgoal mean lies in [-2, 2]
ENERGY_PER_PART = np.array([1, 1, 2], dtype=np.float32)  # paper's symbolic energy per step

_HEADING_RANGE = np.float32(layout.HEADING_RANGE)
_QUARTER = np.float32(np.pi / 2)


def achieved(obs: dict[str, jax.Array]) -> jax.Array:
    """Where the agent is in subgoal space: the normalised sensor.  # [..., 4]"""
    return obs["sensor"]


def mask_action(action: jax.Array, action_mask: jax.Array) -> jax.Array:
    """Masked (base, arm) components become no-ops (0)."""
    return jnp.where(action_mask > 0, action, 0).astype(action.dtype)


def wrap_unit(x: jax.Array) -> jax.Array:
    """Wraps a normalised heading difference to [-1, 1)."""
    return x - 2.0 * jnp.floor((x + 1.0) / 2.0)


def difference(subgoal_abs: jax.Array, x: jax.Array) -> jax.Array:
    """x* − x with the heading component wrapped to [-1, 1).  # [..., 4]"""
    diff = subgoal_abs - x
    return diff.at[..., 2].set(wrap_unit(diff[..., 2]))


def relative(subgoal_abs: jax.Array, x: jax.Array) -> jax.Array:
    """The LL's view of the subgoal: x* − x, its (row, col) part rotated into the agent frame.

    With east = +col and north = −row, the world vector (d_col, −d_row) is rotated by −θ into
    (forward, left). Heading and door differences pass through (heading wrapped).  # [..., 4]
    """
    diff = difference(subgoal_abs, x)
    theta = x[..., 2] * _HEADING_RANGE
    cos, sin = jnp.cos(theta), jnp.sin(theta)
    east, north = diff[..., 1], -diff[..., 0]
    forward = cos * east + sin * north
    left = -sin * east + cos * north
    return jnp.stack([forward, left, diff[..., 2], diff[..., 3]], axis=-1)


def to_grid(x: jax.Array) -> jax.Array:
    """Rounds a subgoal-space point to whole cells, orientations {0..3} and door states {1..5}.

    # [..., 4] int32: (row, col, orientation, door)
    """
    row = jnp.round((x[..., 0] + 1.0) * 5.0)
    col = jnp.round((x[..., 1] + 1.0) * 5.0)
    orientation = jnp.mod(jnp.round(x[..., 2] * _HEADING_RANGE / _QUARTER), 4.0)
    door = jnp.round(x[..., 3] * 2.0 + 3.0)
    return jnp.stack([row, col, orientation, door], axis=-1).astype(jnp.int32)


def reached(subgoal_abs: jax.Array, x: jax.Array, subgoal_mask: jax.Array) -> jax.Array:
    """True when every masked component of x matches x* after rounding both to the grid."""
    match = to_grid(subgoal_abs) == to_grid(x)
    return jnp.all(match | (subgoal_mask <= 0), axis=-1)


def original_potential(subgoal_abs: jax.Array, x: jax.Array, subgoal_mask: jax.Array) -> jax.Array:
    """The authors' toy LL potential: masked L1 over (row, col, door) to the rounded x*, in cells
    and door states, minus m_θ·cos(θ − θ*). The intrinsic reward is φ_t − φ_{t+1}."""
    goal, now = to_grid(subgoal_abs), to_grid(x)
    l1_mask = subgoal_mask[..., jnp.array([0, 1, 3])]
    l1 = jnp.sum(l1_mask * jnp.abs(goal - now)[..., jnp.array([0, 1, 3])], axis=-1)
    theta_goal = goal[..., 2].astype(jnp.float32) * _QUARTER
    theta = x[..., 2] * _HEADING_RANGE
    return l1 - subgoal_mask[..., 2] * jnp.cos(theta - theta_goal)


SUBGOAL_SPACE = SubgoalSpace(
    dim=SUBGOAL_DIM,
    half_range=SUBGOAL_HALF_RANGE,
    selector_names=SELECTOR_NAMES,
    action_masks=ACTION_MASKS,
    subgoal_masks=SUBGOAL_MASKS,
    energy=ENERGY_PER_PART,
    achieved=achieved,
    difference=difference,
    relative=lambda subgoal_abs, obs: relative(subgoal_abs, achieved(obs)),
    reached=reached,
    mask_action=mask_action,
    defaults=HRLDefaults(
        option_len=4,
        subgoal_init_std=(0.1, 0.1, 0.25, 0.25),
        subgoal_min_std=(0.1, 0.1, 0.25, 0.25),
    ),
    potential=original_potential,
)
