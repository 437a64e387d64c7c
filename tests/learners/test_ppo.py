"""Flat recurrent PPO: update invariants, chunked ≡ single scan, vmapped seeds, learning."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.learners import ppo
from hrl4in_jax.learners.api import run_updates

NUM_UPDATES = 4
SMALL = TrainConfig(
    env=EnvConfig(toy=ToyConfig(max_steps=6)),  # truncations inside every rollout
    network=NetworkConfig(hidden_size=32, gru_size=16),
    ppo=PPOConfig(lr=1e-3, update_epochs=2, num_minibatches=2, anneal_clip=True),
    num_envs=4,
    num_steps=8,
    total_env_steps=4 * 8 * NUM_UPDATES,
)
METRICS = (
    "env_steps",
    "episodes",
    "episode_return",
    "episode_length",
    "success",
    "loss/total",
    "loss/policy",
    "loss/value",
    "loss/entropy",
    "approx_kl",
    "clip_frac",
    "grad_norm",
    "lr",
    "nonfinite",
)


@pytest.fixture(scope="module")
def learner():
    return ppo.learner(SMALL)


@pytest.fixture(scope="module")
def chunk(learner):
    """The compiled chunk of 2 updates, reused across tests."""
    return jax.jit(lambda s: run_updates(learner, s, 2))


@pytest.fixture(scope="module")
def start(learner):
    return jax.jit(learner.init)(jax.random.PRNGKey(0))


@pytest.fixture(scope="module")
def chunked(chunk, start):
    s1, m1 = chunk(start)
    s2, m2 = chunk(s1)
    return s2, jax.tree.map(lambda a, b: np.concatenate([a, b]), m1, m2)


def _assert_trees_equal(a, b):
    for (path, x), y in zip(
        jax.tree_util.tree_leaves_with_path(a), jax.tree.leaves(b), strict=True
    ):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=str(path))


def test_train_state_holds_raw_key_and_int32_counter(start):
    assert start.key.dtype == jnp.uint32 and start.key.shape == (2,)
    assert start.update.dtype == jnp.int32 and int(start.update) == 0
    assert start.hidden.shape == (4, 16) and bool(start.episode_start.all())


def test_metrics_are_the_documented_finite_scalars(chunked):
    state, metrics = chunked
    for name in METRICS:
        assert metrics[name].shape == (NUM_UPDATES,), name
        assert np.all(np.isfinite(metrics[name])), name
    np.testing.assert_array_equal(metrics["env_steps"], 32 * np.arange(1, NUM_UPDATES + 1))
    assert np.all(metrics["episodes"] >= 4)  # max_steps=6 < num_steps=8
    assert np.all(metrics["nonfinite"] == 0)
    np.testing.assert_allclose(metrics["lr"], 1e-3 * (1 - np.arange(NUM_UPDATES) / NUM_UPDATES))
    np.testing.assert_allclose(metrics["clip_eps"], 0.2 * (1 - np.arange(NUM_UPDATES) / 4))
    assert int(state.update) == NUM_UPDATES


def test_ppo_ratio_is_one_on_the_first_minibatch_of_the_first_epoch(chunked):
    """The first minibatch is replayed with the rollout's own parameters: any done-alignment or
    hidden-state mismatch would show here as ratio ≠ 1. Rollout and replay-under-grad are
    compiled separately, so they agree to float32 rounding (a few ulp), not bit for bit."""
    _, metrics = chunked
    assert np.all(metrics["ratio_dev_first"] < 1e-6)
    assert np.all(metrics["ratio_max_dev"] > 1e-4)  # later minibatches do move the policy


def test_chunked_updates_equal_one_scan_exactly(learner, start, chunked):
    whole = jax.jit(lambda s: run_updates(learner, s, NUM_UPDATES))(start)
    _assert_trees_equal(chunked[0], whole[0])
    _assert_trees_equal(chunked[1], whole[1])


def test_vmapped_seeds_equal_seeds_run_one_by_one(learner, chunk):
    keys = jax.random.split(jax.random.PRNGKey(7), 2)
    states, metrics = jax.jit(jax.vmap(lambda k: run_updates(learner, learner.init(k), 2)))(keys)
    init = jax.jit(learner.init)
    for i in range(2):
        single, single_metrics = chunk(init(keys[i]))
        for x, y in zip(jax.tree.leaves(states), jax.tree.leaves(single), strict=True):
            np.testing.assert_allclose(np.asarray(x)[i], np.asarray(y), rtol=1e-5, atol=1e-5)
        for k in single_metrics:
            np.testing.assert_allclose(metrics[k][i], single_metrics[k], rtol=1e-4, atol=1e-5)


def test_nonfinite_params_raise_the_flag(chunk, start):
    bad = start.replace(
        params=jax.tree.map(lambda x: x.at[(0,) * x.ndim].set(jnp.nan), start.params)
    )
    _, metrics = chunk(bad)
    assert np.all(np.asarray(metrics["nonfinite"]) == 1)


def test_invalid_config_fails_before_compiling():
    bad = TrainConfig(env=EnvConfig(toy=ToyConfig(start_radius=-1)))
    with pytest.raises(ValueError, match="env.toy.start_radius: expected a non-negative integer"):
        ppo.learner(bad)


@pytest.mark.slow
def test_flat_ppo_solves_the_nearby_start_toy_task():
    """Reduced task: start 1–3 cells from the target in its room, time limit 12 steps (a random
    policy succeeds in ~16 % of episodes). ~120k env steps."""
    config = TrainConfig(
        env=EnvConfig(toy=ToyConfig(max_steps=12, start_radius=3)),
        network=NetworkConfig(hidden_size=64, gru_size=32),
        ppo=PPOConfig(lr=3e-3, num_minibatches=4),
        num_envs=64,
        num_steps=16,
        total_env_steps=64 * 16 * 120,
    )
    _, metrics = ppo.run_jitted(config, jax.random.PRNGKey(0))
    success = np.asarray(metrics["success"])
    assert success[:5].mean() < 0.4
    assert success[-10:].mean() >= 0.9, success[::10]
