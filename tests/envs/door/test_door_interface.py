"""The HRL4IN interface: masks, subgoal scale and the base-frame rotation, against numpy."""

import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import interface
from hrl4in_jax.envs.door.observations import STATE_SIZE, STATE_SLICES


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
