"""HAC's critic targets stay in [-H, 0]; floored items get -H; a step moves (and reports) only
when active."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.nn.goal_mlp import Q_INIT, BoundedCritic, GoalActor
from hrl4in_jax.rl.hac_items import ACTION, Items, box_reached
from hrl4in_jax.rl.hac_sgd import Level, critic_targets, init_params, level_step
from hrl4in_jax.rl.ppo_update import make_optimizer

H, B = 10.0, 64


def _level(gamma=0.98):
    return Level(
        actor=GoalActor((0.0,), (1.0,), (16,)),
        critic=BoundedCritic(H, (16,)),
        reached=box_reached(jnp.array([0.1])),
        horizon=H,
        gamma=gamma,
        actor_lr=1e-2,
        critic_lr=1e-2,
        her_goals=2,
    )


def _items(key, reward, finished, floor):
    k = jax.random.split(key, 4)
    x = lambda i, d: jax.random.normal(k[i], (B, d))
    return Items(
        state=x(0, 2),
        action=jnp.tanh(x(1, 1)),
        next_state=x(2, 2),
        goal=x(3, 1),
        reward=reward,
        finished=finished,
        floor=floor,
        kind=jnp.full((B,), ACTION),
        goal_from_start=jnp.zeros((B,)),
    )


def test_an_untrained_critic_starts_at_the_official_optimistic_value():
    level = _level()
    params = init_params(level, jax.random.key(0), jnp.zeros(2), jnp.zeros(1))
    zeros = jnp.zeros((1,))
    q = level.critic.apply(params["critic"], jnp.zeros(2), zeros, zeros)
    assert abs(float(q) - Q_INIT) < 1e-3


def test_targets_are_clipped_to_minus_h_and_zero_and_floored_items_get_minus_h():
    level = _level(gamma=1.5)  # an overshooting discount: unclipped targets would leave [-H, 0]
    params = init_params(level, jax.random.key(1), jnp.zeros(2), jnp.zeros(1))
    big = jax.tree.map(lambda p: 30.0 * p, params)  # saturating critic outputs near ±H
    key = jax.random.key(2)
    reward = jnp.where(jnp.arange(B) % 2 == 0, 0.0, -1.0)
    finished = jnp.arange(B) % 4 == 0
    floor = jnp.arange(B) % 5 == 0
    for p in (params, big):
        y = np.asarray(critic_targets(level, p, _items(key, reward, finished, floor)))
        assert np.all(y >= -H) and np.all(y <= 0.0)
        np.testing.assert_array_equal(y[np.asarray(floor)], -H)
        done = np.asarray(finished & ~floor)
        np.testing.assert_array_equal(y[done], np.asarray(reward)[done])


def _step(active, seed=3):
    """One `level_step` from fresh networks on random unfinished items: (params before, after,
    metrics)."""
    level = _level()
    optimizer = make_optimizer(1e9)
    params = init_params(level, jax.random.key(seed), jnp.zeros(2), jnp.zeros(1))
    opt = {k: optimizer.init(v) for k, v in params.items()}
    items = _items(jax.random.key(seed + 1), -jnp.ones(B), jnp.zeros(B, bool), jnp.zeros(B, bool))
    after, _, metrics = level_step(level, optimizer, params, opt, items, jnp.bool_(active))
    return params, after, metrics


def test_a_step_moves_both_networks_only_when_active():
    params, same, zeros = _step(False)
    _, moved, metrics = _step(True)
    for name in ("actor", "critic"):
        leaves = zip(jax.tree.leaves(params[name]), jax.tree.leaves(same[name]), strict=True)
        assert all(np.array_equal(a, b) for a, b in leaves)
        diff = zip(jax.tree.leaves(params[name]), jax.tree.leaves(moved[name]), strict=True)
        assert any(not np.array_equal(a, b) for a, b in diff)
    assert -H <= float(metrics["q_min"]) <= float(metrics["q_max"]) <= 0.0
    assert float(metrics["target_min"]) >= -H and float(metrics["target_max"]) <= 0.0
    assert all(float(v) == 0.0 for v in zeros.values())  # a step that did not run reports 0
