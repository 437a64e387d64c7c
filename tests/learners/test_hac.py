"""HAC: config errors, chunked ≡ single scan, its metrics and bounds, and the point-mass solve."""

import dataclasses

import jax
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig, HACConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.eval.batch import evaluate_learned
from hrl4in_jax.learners import hac
from hrl4in_jax.learners.api import run_updates
from hrl4in_jax.learners.hac import ENTRY, grad_steps_per_update, ring_capacities
from hrl4in_jax.learners.registry import entry
from hrl4in_jax.presets import PRESETS

SMALL = TrainConfig(
    algo="hac",
    env=EnvConfig(name="point", point=PointConfig(max_steps=9)),
    hac=HACConfig(horizon=3, hidden=(16,), batch_size=16, learning_starts=0, buffer_episodes=20),
    ppo=PPOConfig(num_minibatches=1),
    num_envs=4,
    num_steps=10,
    total_env_steps=4 * 10 * 4,
)


@pytest.fixture(scope="module")
def learner():
    return hac.learner(SMALL)


@pytest.fixture(scope="module")
def start(learner):
    return jax.jit(learner.init)(jax.random.PRNGKey(0))


@pytest.fixture(scope="module")
def two_updates(learner, start):
    return jax.jit(lambda s: run_updates(learner, s, 2))(start)


def test_registered_as_hac():
    assert entry("hac") is ENTRY


def test_sizes_follow_the_config():
    assert grad_steps_per_update(SMALL) == 2  # 40 per 1000 of the 40 steps an update collects
    # level 0: 20 episodes × min(9 steps, 3 × 3) rows over 4 envs; level 1: 20 × 3 rows
    assert ring_capacities(SMALL) == (45, 15)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(hac=HACConfig(horizon=0)), r"hac.horizon: expected a positive integer, got 0"),
        (dict(hac=HACConfig(gamma=1.5)), r"hac.gamma: expected a number in \[0, 1\], got 1.5"),
        (dict(hac=HACConfig(hidden=())), r"hac.hidden: expected at least one layer width"),
        (
            dict(env=EnvConfig(name="point", timeout_terminal=True)),
            r"env.timeout_terminal: HAC bootstraps on time limits",
        ),
        (dict(env=EnvConfig(name="toy")), r"algo: env 'toy' has no goal space for hac"),
        (
            dict(hac=HACConfig(subgoal_threshold=(0.1,))),
            r"hac.subgoal_threshold: expected 2 values for env 'point', got 1",
        ),
    ],
)
def test_bad_fields_are_one_line_errors(change, message):
    with pytest.raises(ValueError, match=message) as error:
        hac.learner(dataclasses.replace(SMALL, **change))
    assert "\n" not in str(error.value)


def test_two_updates_in_one_scan_equal_two_chunks_of_one(learner, start, two_updates):
    one = jax.jit(lambda s: run_updates(learner, s, 1))
    s1, _ = one(start)
    s2, _ = one(s1)
    whole, _ = two_updates
    for a, b in zip(jax.tree.leaves(whole), jax.tree.leaves(s2), strict=True):
        np.testing.assert_array_equal(a, b)


def test_metrics_are_finite_and_the_values_stay_in_their_bounds(two_updates):
    ts, metrics = two_updates
    h = SMALL.hac.horizon
    for name, values in metrics.items():
        if not (name == "success" or name.startswith("episode_")):
            assert np.all(np.isfinite(values)), name
    for level in ("low/", "high/"):
        assert np.all(metrics[level + "target_min"] >= -h)
        assert np.all(metrics[level + "target_max"] <= 0)
        assert np.all(metrics[level + "q_min"] >= -h) and np.all(metrics[level + "q_max"] <= 0)
        assert np.all(metrics[level + "buffer_rows"] > 0)
    assert metrics["learning"].tolist() == [1, 1] and metrics["nonfinite"].tolist() == [0, 0]
    for name in ("low/subgoal_hit_rate", "high/penalty_rate", "high/test_rate"):
        assert np.all((metrics[name] >= 0) & (metrics[name] <= 1)), name
    assert metrics["env_steps"].tolist() == [40, 80] and int(ts.update) == 2


@pytest.mark.slow
def test_point_hac_preset_solves_the_point_env_for_several_seeds():
    config = dataclasses.replace(PRESETS["point-hac"].config, num_seeds=3)
    learner = hac.learner(config)
    keys = jax.random.split(jax.random.PRNGKey(0), config.num_seeds)
    states = jax.jit(jax.vmap(learner.init))(keys)
    states, metrics = jax.jit(jax.vmap(lambda s: run_updates(learner, s, config.num_updates)))(
        states
    )
    params = jax.vmap(ENTRY.policy_params)(states)
    records = evaluate_learned(config, params, True, episodes=200, seed_axis=True)
    success = records["success"].mean(axis=1)  # [seeds], greedy, the top level uncapped
    assert np.all(success >= 0.9), success
    hits = np.asarray(metrics["low/subgoal_hit_rate"])  # [seeds, updates], while exploring
    assert np.all(hits[:, -10:].mean(axis=1) > 2 * hits[:, :10].mean(axis=1))


def test_door_hac_preset_keeps_the_spec_parity_settings():
    config = PRESETS["door-hac"].config
    hac = config.hac
    assert (config.algo, config.env.name, config.env.door.depth_resolution) == ("hac", "door", None)
    assert (hac.horizon, hac.top_horizon, hac.subgoal_test_prob, hac.her_goals) == (50, 50, 0.3, 2)
    assert (hac.gamma, hac.hidden, hac.actor_lr, hac.critic_lr) == (0.98, (64, 64, 64), 1e-3, 1e-3)
    assert (hac.batch_size, hac.grad_steps_per_1k_steps, hac.buffer_episodes) == (1024, 40.0, 500)
    assert (hac.random_action_prob, hac.action_noise, hac.subgoal_noise) == (0.3, 0.2, 0.2)
    assert hac.subgoal_threshold is None and hac.max_grad_norm is None  # the env's 0.05 m box
    assert config.env.max_steps == 1000 and not config.env.timeout_terminal
    assert config.num_updates * config.steps_per_update >= 49_900_000
    assert grad_steps_per_update(config) == 2560  # spec 9.5: 40 × 64 envs × 1000 steps / 1000


def test_the_evaluated_policy_proposes_every_h_steps_without_a_cap(learner, start):
    # subgoals are never reached (a tiny box), so each lasts H = 3 steps; 4 proposals in the
    # 10 steps although training caps a top-level sequence at high_horizon = 2 attempts
    config = dataclasses.replace(
        SMALL,
        env=EnvConfig(name="point", point=PointConfig(max_steps=10, goal_radius=1e-6)),
        hac=dataclasses.replace(SMALL.hac, high_horizon=2, subgoal_threshold=(1e-9, 1e-9)),
    )
    records = evaluate_learned(
        config, ENTRY.policy_params(start), True, episodes=3, keep_trajectory=True
    )
    decisions = np.asarray(records["traj/decision"])
    assert decisions.tolist() == [[True, False, False] * 3 + [True]] * 3
    assert np.all(records["length"] == 10) and np.all(records["options"] == 4)
