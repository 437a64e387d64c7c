"""The optional potential-based shaping: off by default, and it pays exactly 0.1 per cell."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.toy import ToyEnv, make_state
from hrl4in_jax.envs.toy.solver import optimal_action


def _potential(row, col, door, target_row, target_col):
    """An independent statement of the authors' potential (L1 via the door from the left)."""
    if col < 5:
        return abs(row - 5) + abs(col - 5) + (5 - door) + abs(5 - target_row) + abs(5 - target_col)
    return abs(row - target_row) + abs(col - target_col)


def test_shaping_is_off_by_default_and_pays_potential_differences():
    plain, shaped = ToyEnv(), ToyEnv(shaped_reward=True)
    start = make_state(5, 4, 1, 2, 8)
    key = jax.random.PRNGKey(0)
    a, b = plain.reset_to(start, key), shaped.reset_to(start, key)
    step_a, step_b = jax.jit(plain.step), jax.jit(shaped.step)
    total_shaping = 0.0
    while not bool(b.done):
        s = b.env_state
        before = _potential(int(s.row), int(s.col), int(s.door), 2, 8)
        action = optimal_action(s)
        a, b = step_a(a, action), step_b(b, action)
        s = b.env_state
        after = _potential(int(s.row), int(s.col), int(s.door), 2, 8)
        np.testing.assert_allclose(b.reward - a.reward, 0.1 * (before - after), atol=1e-6)
        total_shaping += float(b.reward - a.reward)
    assert bool(b.terminated)
    np.testing.assert_allclose(total_shaping, 0.1 * _potential(5, 4, 1, 2, 8), atol=1e-5)
    assert jnp.issubdtype(b.reward.dtype, jnp.floating)
