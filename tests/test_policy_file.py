"""A saved policy file loads back into a policy that acts exactly as the evaluator's."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hrl4in_jax
from hrl4in_jax.config import EnvConfig, HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.eval.batch import evaluation_env, selectors
from hrl4in_jax.eval.episodes import run_episodes
from hrl4in_jax.eval.policies import learned_policy
from hrl4in_jax.learners import registry

MAX_STEPS = 40
CONFIG = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(toy=ToyConfig(max_steps=MAX_STEPS)),
    network=NetworkConfig(hidden_size=16, gru_size=16),
    ppo=PPOConfig(num_minibatches=2, update_epochs=1),
    hrl=HRLConfig(hl=PPOConfig(num_minibatches=2, update_epochs=1)),
    num_envs=4,
    num_steps=16,
    total_env_steps=4 * 16 * 2,
)


def _random_params(config):
    """The learner's initial policy parameters, each moved by noise of scale 0.3, so that no
    head keeps its near-zero init (cheaper than compiling an update to get there)."""
    learner = registry.make_learner(config)
    params = registry.entry(config.algo).policy_params(jax.jit(learner.init)(jax.random.PRNGKey(0)))
    leaves, tree = jax.tree.flatten(params)
    keys = jax.random.split(jax.random.PRNGKey(1), len(leaves))
    moved = [
        x + 0.3 * jax.random.normal(k, x.shape, x.dtype) for x, k in zip(leaves, keys, strict=True)
    ]
    return jax.tree.unflatten(tree, moved)


@pytest.mark.parametrize("algo", ["hrl4in", "ppo"])
def test_loaded_policy_reproduces_the_evaluators_episodes(tmp_path, algo):
    config = dataclasses.replace(CONFIG, algo=algo)
    params = _random_params(config)
    path = hrl4in_jax.save_policy(tmp_path / "policy.npz", config, params)
    policy = hrl4in_jax.load_policy(path)
    assert policy.config == config

    env = evaluation_env(config)
    names, energy = selectors(env)
    n = 6
    first = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(5), n))
    key = jax.random.PRNGKey(7)
    reference = jax.jit(
        lambda p, f, k: run_episodes(
            env, learned_policy(config, False, len(names) - 1), p, f, k,
            max_steps=MAX_STEPS, energy_per_selector=energy,
        )
    )(params, first, key)  # fmt: skip

    # the evaluator's loop, acting through the loaded policy
    step = jax.jit(jax.vmap(env.step))
    state, carry = first, policy.initial_carry(n)
    done = np.zeros(n, bool)
    length, ret = np.zeros(n, int), np.zeros(n)
    for _ in range(MAX_STEPS):
        key, act_key = jax.random.split(key)
        action, carry = policy.act(state.obs, carry, act_key)
        nxt = step(state, action)
        live = ~done
        length += live
        ret += np.where(live, np.asarray(nxt.reward), 0.0)
        keep = lambda a, b, m=live: jnp.where(jnp.reshape(m, m.shape + (1,) * (a.ndim - 1)), a, b)
        state = jax.tree.map(keep, nxt, state)
        done |= live & np.asarray(nxt.done)
        if done.all():
            break
    np.testing.assert_array_equal(length, reference["length"])
    np.testing.assert_allclose(ret, reference["return"], rtol=1e-6, atol=1e-6)


def test_a_file_that_is_not_a_policy_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="policy: .* is not a readable policy file"):
        hrl4in_jax.load_policy(bad)
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="is not a hrl4in_jax.policy/1 file"):
        hrl4in_jax.load_policy(tmp_path / "other.npz")
