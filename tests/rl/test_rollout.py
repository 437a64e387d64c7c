"""The rollout scan on the ToyEnv: storage alignment and the recurrent done-alignment bug."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs import AutoReset, EpisodeStats
from hrl4in_jax.envs.toy import ToyEnv
from hrl4in_jax.nn.actor_critic import ActorCritic, unroll
from hrl4in_jax.nn.heads import MultiDiscreteHead
from hrl4in_jax.rl.rollout import RolloutCarry, collect

N, T, G = 4, 24, 16


@pytest.fixture(scope="module")
def rollout():
    env = EpisodeStats(AutoReset(ToyEnv(max_steps=5)))  # truncations inside the rollout
    model = ActorCritic(head=MultiDiscreteHead((4, 3)), hidden_size=32, gru_size=G)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), N))
    hidden = jax.random.normal(jax.random.PRNGKey(1), (N, G))  # as if mid-run
    reset = jnp.array([True, False, False, True])
    params = jax.jit(model.init)(jax.random.PRNGKey(2), hidden, state.obs, reset)
    carry0 = RolloutCarry(state, hidden, reset, jax.random.PRNGKey(3))
    carry, traj = jax.jit(lambda p, c: collect(env, model, p, c, T))(params, carry0)
    return model, params, carry0, carry, traj


def test_done_alignment_replay_matches_the_rollout(rollout):
    """Regression for the recurrent done-alignment bug: replaying the stored sequence from the
    rollout's initial hidden state, resetting where `reset[t]` (obs[t] starts an episode), gives
    the rollout's own values and log-probs."""
    model, params, carry0, carry, traj = rollout
    assert bool(traj.truncated.any())
    replay = jax.jit(lambda reset: unroll(model, params, carry0.hidden, traj.obs, reset))
    h_end, dist, values = replay(traj.reset)
    np.testing.assert_allclose(values, traj.value, rtol=0, atol=1e-6)
    np.testing.assert_allclose(dist.log_prob(traj.action), traj.log_prob, rtol=0, atol=1e-6)
    np.testing.assert_allclose(h_end, carry.hidden, rtol=0, atol=1e-6)
    shifted = jnp.concatenate([jnp.zeros_like(traj.reset[:1]), traj.reset[:-1]])  # the bug
    _, _, wrong = replay(shifted)
    assert np.abs(np.asarray(wrong) - np.asarray(traj.value)).max() > 1e-3


def test_reset_flags_follow_the_previous_step_done(rollout):
    _, _, carry0, carry, traj = rollout
    done = np.asarray(traj.terminated | traj.truncated)
    np.testing.assert_array_equal(traj.reset[0], carry0.reset)
    np.testing.assert_array_equal(traj.reset[1:], done[:-1])
    np.testing.assert_array_equal(carry.reset, done[-1])


def test_final_value_is_the_critic_on_the_pre_reset_observation(rollout):
    _, _, _, _, traj = rollout
    done = np.asarray(traj.terminated | traj.truncated)
    # Without a reset the final observation is the next observation, valued in the same state.
    cont = ~done[:-1]
    np.testing.assert_allclose(
        np.asarray(traj.final_value)[:-1][cont], np.asarray(traj.value)[1:][cont], atol=1e-6
    )
    # At a truncation it is not the new episode's first value.
    trunc = np.asarray(traj.truncated)[:-1]
    gap = np.abs(np.asarray(traj.final_value)[:-1] - np.asarray(traj.value)[1:])[trunc]
    assert gap.min() > 0
