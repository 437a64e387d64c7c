"""The door env's reward terms, each a small function; `reward_terms` returns them as a dict.

r = 30 r_success + 2 r_progress - 0.001 r_energy - 0.01 r_collision (+ an optional stage bonus),
the weights configurable (`RewardWeights`) so that an ablation can zero a term. Progress is a
potential difference within the current phase: 1 reach the handle, 2 open the door while
grasping, 3 drive to the goal. When the phase changes the step pays no progress, and the new
phase's potential becomes the reference, so no spurious jump is paid.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.door import constants as C

PHASE_REACH, PHASE_OPEN, PHASE_DRIVE = 1, 2, 3


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """The four terms' weights, signed as they enter the reward; the paper's by default."""

    success: float = C.REWARD_WEIGHTS["success"]
    progress: float = C.REWARD_WEIGHTS["progress"]
    energy: float = C.REWARD_WEIGHTS["energy"]
    collision: float = C.REWARD_WEIGHTS["collision"]

    def __post_init__(self):
        for name, value in dataclasses.asdict(self).items():
            if not math.isfinite(value):
                raise ValueError(f"reward_weights.{name}: expected a finite number, got {value}")

    @classmethod
    def of(cls, weights: RewardWeights | Mapping[str, float]) -> RewardWeights:
        """`weights` itself, or built from a mapping of term name to weight (others default)."""
        if isinstance(weights, RewardWeights):
            return weights
        unknown = sorted(set(weights) - set(C.REWARD_WEIGHTS))
        if unknown:
            raise ValueError(
                f"reward_weights: expected names among {', '.join(C.REWARD_WEIGHTS)}, "
                f"got {', '.join(unknown)}"
            )
        return cls(**{name: float(value) for name, value in weights.items()})


PAPER_WEIGHTS = RewardWeights()


def phase(door_angle: jax.Array, grasped: jax.Array, prev_phase_id=PHASE_REACH) -> jax.Array:
    """The task phase: 3 once the door has been opened, else 2 while grasping, else 1.

    Phases never go back within an episode (a door swinging shut after release keeps phase 3).
    """
    now = jnp.where(
        door_angle > C.DOOR_OPEN_RAD, PHASE_DRIVE, jnp.where(grasped, PHASE_OPEN, PHASE_REACH)
    )
    return jnp.maximum(now, prev_phase_id).astype(jnp.int32)


def goal_distance(base_xy: jax.Array) -> jax.Array:
    """Base-to-goal distance (m), through the doorway while the base is in the start room."""
    goal = jnp.asarray(C.GOAL_XY)
    door = jnp.asarray(C.DOORWAY_XY)
    via_door = jnp.linalg.norm(base_xy - door) + jnp.linalg.norm(door - goal)
    return jnp.where(base_xy[0] < door[0], via_door, jnp.linalg.norm(base_xy - goal))


def potential(
    phase_id: jax.Array, ee_xyz: jax.Array, handle_xyz: jax.Array, door_angle, base_xy
) -> jax.Array:
    """The phase's potential: -EE-handle distance, door angle (rad), or -goal distance."""
    reach = -jnp.linalg.norm(ee_xyz - handle_xyz)
    drive = -goal_distance(base_xy)
    return jnp.select([phase_id == PHASE_REACH, phase_id == PHASE_OPEN], [reach, door_angle], drive)


def progress(phase_id, prev_phase_id, potential_now, prev_potential) -> jax.Array:
    """Potential increase within a phase; 0 on the step where the phase changes."""
    return jnp.where(phase_id == prev_phase_id, potential_now - prev_potential, 0.0)


def success(base_xy: jax.Array) -> jax.Array:
    """1 when the base's xy is within the success radius of the goal."""
    return jnp.linalg.norm(base_xy - jnp.asarray(C.GOAL_XY)) < C.SUCCESS_RADIUS_M


def energy(wheel_speed_norm: jax.Array, arm_speed_norm: jax.Array) -> jax.Array:
    """One count per moving part (wheels, arm) whose fastest joint exceeds the threshold."""
    wheels = jnp.max(jnp.abs(wheel_speed_norm)) > C.ENERGY_THRESHOLD
    arm = jnp.max(jnp.abs(arm_speed_norm)) > C.ENERGY_THRESHOLD
    return wheels.astype(jnp.float32) + arm.astype(jnp.float32)


def collision(contact_dist: jax.Array, is_grasp_contact: jax.Array, grasped) -> jax.Array:
    """1 when any checked pair penetrates, except grasping-arm-door contacts while grasping.

    The MJCF only checks robot-wall, robot-door and arm-self pairs (the planar base has no
    wheel-floor contacts), so every other penetrating contact is a collision.
    """
    counts = (contact_dist < 0.0) & ~(is_grasp_contact & grasped)
    return jnp.any(counts)


def reward_terms(
    *,
    base_xy,
    wheel_speed_norm,
    arm_speed_norm,
    collided,
    phase_id,
    prev_phase_id,
    potential_now,
    prev_potential,
    stage_bonus: bool = False,
) -> dict[str, jax.Array]:
    """Every unweighted term as float32; `stage` is 0 unless `stage_bonus` is on.

    The env passes each joint's largest |normalised speed| and whether any contact counted over
    all of a step's physics substeps, so a fast or colliding substep is not missed.
    """
    advanced = (phase_id > prev_phase_id) & stage_bonus
    return {
        "success": success(base_xy).astype(jnp.float32),
        "progress": progress(phase_id, prev_phase_id, potential_now, prev_potential),
        "energy": energy(wheel_speed_norm, arm_speed_norm),
        "collision": jnp.asarray(collided).astype(jnp.float32),
        "stage": advanced.astype(jnp.float32),
    }


def total(terms: dict[str, jax.Array], weights: RewardWeights = PAPER_WEIGHTS) -> jax.Array:
    """The weighted sum of the terms; the stage indicator pays `STAGE_BONUS` whatever the
    weights (the authors' w_success / 2 at the paper's weights), so zeroing success leaves it."""
    weight = dict(dataclasses.asdict(weights), stage=C.STAGE_BONUS)
    return sum(weight[name] * value for name, value in terms.items())
