"""The rollout scan of the flat agent on the ToyEnv: storage alignment and the recurrent
done-alignment bug."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs import AutoReset, EpisodeStats
from hrl4in_jax.envs.toy import ToyEnv
from hrl4in_jax.nn.actor_critic import ActorCritic, unroll
from hrl4in_jax.nn.heads import MultiDiscreteHead
from hrl4in_jax.rl.flat_agent import FlatMemory, flat_agent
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
    carry0 = RolloutCarry(state, FlatMemory(hidden, reset), jax.random.PRNGKey(3))
    agent = flat_agent(model, bootstrap_truncation=True)
    carry, traj = jax.jit(lambda p, c: collect(env, agent, p, c, T))(params, carry0)
    return model, params, carry0.memory, carry.memory, traj


def test_done_alignment_replay_matches_the_rollout(rollout):
    """Regression for the recurrent done-alignment bug: replaying the stored sequence from the
    rollout's initial hidden state, resetting where `reset[t]` (obs[t] starts an episode), gives
    the rollout's own values and log-probs."""
    model, params, memory0, memory, traj = rollout
    policy = traj.agent.policy
    assert bool(traj.truncated.any())
    replay = jax.jit(lambda reset: unroll(model, params, memory0.hidden, traj.obs, reset))
    h_end, dist, values = replay(policy.reset)
    np.testing.assert_allclose(values, policy.value, rtol=0, atol=1e-6)
    np.testing.assert_allclose(dist.log_prob(policy.action), policy.log_prob, rtol=0, atol=1e-6)
    np.testing.assert_allclose(h_end, memory.hidden, rtol=0, atol=1e-6)
    shifted = jnp.concatenate([jnp.zeros_like(policy.reset[:1]), policy.reset[:-1]])  # the bug
    _, _, wrong = replay(shifted)
    assert np.abs(np.asarray(wrong) - np.asarray(policy.value)).max() > 1e-3


def test_reset_flags_follow_the_previous_step_done(rollout):
    _, _, memory0, memory, traj = rollout
    done = np.asarray(traj.terminated | traj.truncated)
    reset = np.asarray(traj.agent.policy.reset)
    np.testing.assert_array_equal(reset[0], memory0.episode_start)
    np.testing.assert_array_equal(reset[1:], done[:-1])
    np.testing.assert_array_equal(memory.episode_start, done[-1])


def test_final_value_is_the_critic_on_the_pre_reset_observation(rollout):
    _, _, _, _, traj = rollout
    done = np.asarray(traj.terminated | traj.truncated)
    final_value, value = np.asarray(traj.agent.final_value), np.asarray(traj.agent.policy.value)
    # Without a reset the final observation is the next observation, valued in the same state.
    cont = ~done[:-1]
    np.testing.assert_allclose(final_value[:-1][cont], value[1:][cont], atol=1e-6)
    # At a truncation it is not the new episode's first value.
    trunc = np.asarray(traj.truncated)[:-1]
    gap = np.abs(final_value[:-1] - value[1:])[trunc]
    assert gap.min() > 0
