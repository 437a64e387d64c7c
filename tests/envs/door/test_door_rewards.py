"""Reward terms and the grasp switch on hand-built states, against plain-Python expectations."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import grasp, rewards
from hrl4in_jax.envs.door.rewards import PHASE_DRIVE, PHASE_OPEN, PHASE_REACH

HANDLE = np.array([-0.19, 0.35, 0.85], np.float32)


def test_phases_and_their_monotonicity():
    assert rewards.phase(0.0, False) == PHASE_REACH
    assert rewards.phase(0.5, True) == PHASE_OPEN
    assert rewards.phase(1.7, False) == PHASE_DRIVE
    assert rewards.phase(1.4, False, PHASE_DRIVE) == PHASE_DRIVE  # door swung back after release


def test_goal_distance_goes_through_the_doorway():
    start = jnp.array([-2.5, 0.0])
    expected = 2.5 + math.hypot(2.5, 1.0)
    assert float(rewards.goal_distance(start)) == pytest.approx(expected, rel=1e-6)
    assert float(rewards.goal_distance(jnp.array([1.5, 1.0]))) == pytest.approx(1.0)


def _progress_path(path):
    """Summed progress along a list of (ee, door_angle, grasped, base_xy) states."""
    total, steps = 0.0, []
    prev_phase = prev_pot = None
    for ee, door, grasped, base in path:
        ph = rewards.phase(door, grasped, PHASE_REACH if prev_phase is None else prev_phase)
        pot = rewards.potential(ph, jnp.asarray(ee), HANDLE, door, jnp.asarray(base))
        if prev_phase is not None:
            step = float(rewards.progress(ph, prev_phase, pot, prev_pot))
            steps.append(step)
            total += step
        prev_phase, prev_pot = ph, pot
    return total, steps


def test_no_jump_at_phase_switches():
    base = (-0.7, 0.25)
    path = [
        (HANDLE + [-0.5, 0, 0], 0.0, False, base),
        (HANDLE + [-0.2, 0, 0], 0.0, False, base),
        (HANDLE + [-0.05, 0, 0], 0.0, True, base),  # grasp attaches: phase 1 -> 2
        (HANDLE, 0.8, True, base),
        (HANDLE, 1.6, False, (-1.0, -1.1)),  # door open: phase 2 -> 3
        (HANDLE, 1.6, False, (-0.5, -0.5)),
    ]
    total, steps = _progress_path(path)
    assert steps[0] == pytest.approx(0.3, abs=1e-5)
    assert steps[1] == 0.0 and steps[3] == 0.0  # the switching steps pay nothing
    assert steps[2] == pytest.approx(0.8, abs=1e-5)
    d_before = math.hypot(1.0, 1.1) - math.hypot(0.5, 0.5)
    assert steps[4] == pytest.approx(d_before, abs=1e-4)
    assert total == pytest.approx(sum(steps))


def test_success_energy_and_weights():
    goal = np.asarray(C.GOAL_XY)
    assert bool(rewards.success(jnp.asarray(goal + [0.49, 0.0])))
    assert not bool(rewards.success(jnp.asarray(goal + [0.51, 0.0])))
    still, moving = jnp.zeros(2), jnp.array([0.0, 0.2])
    assert float(rewards.energy(still, jnp.zeros(5))) == 0.0
    assert float(rewards.energy(moving, jnp.zeros(5))) == 1.0
    assert float(rewards.energy(moving, jnp.full(5, -0.2))) == 2.0
    terms = {"success": 1.0, "progress": 0.5, "energy": 2.0, "collision": 1.0, "stage": 1.0}
    assert float(rewards.total(terms)) == pytest.approx(30 + 1 - 0.002 - 0.01 + 15)
    no_success = rewards.RewardWeights(success=0.0)
    assert float(rewards.total(terms, no_success)) == pytest.approx(1 - 0.002 - 0.01 + 15)


def test_reward_weights_from_a_mapping_and_bad_ones():
    assert rewards.RewardWeights.of({}) == rewards.PAPER_WEIGHTS
    assert rewards.RewardWeights(30.0, 2.0, -0.001, -0.01) == rewards.PAPER_WEIGHTS
    weights = rewards.RewardWeights.of({"energy": 0, "collision": -1})
    assert (weights.success, weights.energy, weights.collision) == (30.0, 0.0, -1.0)
    assert rewards.RewardWeights.of(weights) is weights
    with pytest.raises(ValueError, match="expected names among success, progress, energy"):
        rewards.RewardWeights.of({"succes": 1.0})
    with pytest.raises(ValueError, match="reward_weights.progress: expected a finite number"):
        rewards.RewardWeights(progress=math.inf)


def test_collision_excludes_grasp_contacts():
    dist = jnp.array([0.5, -0.01, 1.0])
    is_grasp = jnp.array([False, True, False])
    assert bool(rewards.collision(dist, is_grasp, jnp.bool_(False)))
    assert not bool(rewards.collision(dist, is_grasp, jnp.bool_(True)))
    other = jnp.array([-0.01, 0.5, 1.0])
    assert bool(rewards.collision(other, is_grasp, jnp.bool_(True)))


@pytest.mark.parametrize(
    ("offset", "door", "grasped", "latched", "expect_grasp", "expect_latch"),
    [
        (0.09, 0.0, False, True, True, False),  # attaches within 0.1 m; latch released
        (0.11, 0.0, False, True, False, True),  # too far
        (0.05, 1.0, True, False, True, False),  # held while opening
        (0.0, math.radians(91), True, False, False, False),  # released past 90 degrees
        (0.05, math.radians(95), False, False, False, False),  # no re-grasp of an open door
    ],
)
def test_grasp_switch(door_env, offset, door, grasped, latched, expect_grasp, expect_latch):
    ids = door_env.ids
    eq = np.zeros(2, bool)
    eq[ids.grasp_eq], eq[ids.latch_eq] = grasped, latched
    ee = HANDLE + np.array([0.0, offset, 0.0], np.float32)
    out = grasp.update(ids, jnp.asarray(eq), jnp.asarray(ee), jnp.asarray(HANDLE), door)
    assert bool(out[ids.grasp_eq]) == expect_grasp
    assert bool(out[ids.latch_eq]) == expect_latch
