"""Invariants of the ToyEnv under any start and any (even out-of-range) actions, by hypothesis."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import toy_rules_model as model
from hypothesis import given, settings
from hypothesis import strategies as st

from hrl4in_jax.envs import AutoReset, EpisodeStats
from hrl4in_jax.envs.toy import ToyEnv, make_state

HORIZON = 30
LONG = 1100  # more than two time limits
BATCH = 16

cells = st.sampled_from(model.free_cells())
in_doorway = st.tuples(
    st.just(model.DOOR), st.integers(0, 3), st.just(5), cells, st.integers(0, 499)
)
starts = st.one_of(
    st.tuples(cells, st.integers(0, 3), st.integers(1, 5), cells, st.integers(0, 499)), in_doorway
)
actions = st.lists(
    st.tuples(st.integers(-3, 7), st.integers(-3, 6)), min_size=HORIZON, max_size=HORIZON
)


@functools.cache
def _rollout():
    env = ToyEnv(global_map=True)

    def run(start, acts):
        def body(state, a):
            state = env.step(state, a)
            return state, state

        return jax.lax.scan(body, env.reset_to(start, jax.random.key(0)), acts)[1]

    return jax.jit(run)


@settings(max_examples=60, deadline=None)
@given(starts, actions)
def test_never_in_a_wall_door_in_range_obs_bounded(start, acts):
    (row, col), o, door, (target_row, target_col), n = start
    s0 = make_state(row, col, o, target_row, target_col, door, n)
    out = jax.device_get(_rollout()(s0, jnp.asarray(acts, jnp.int32)))
    es = out.env_state
    for r, c, d in zip(es.row.tolist(), es.col.tolist(), es.door.tolist(), strict=True):
        assert not model.is_wall(r, c)
        assert (r, c) != model.DOOR or d == 5
        assert 1 <= d <= 5
    np.testing.assert_array_equal(es.step_count, n + 1 + np.arange(HORIZON))
    for name, spec in ToyEnv(global_map=True).observation_spec.items():
        assert np.all(out.obs[name] >= spec.low) and np.all(out.obs[name] <= spec.high), name
    assert not np.any(out.terminated & out.truncated)
    np.testing.assert_array_equal(out.truncated, ~out.terminated & (es.step_count >= 500))


@functools.cache
def _long_run():
    env = EpisodeStats(AutoReset(ToyEnv()))

    def run(key, p_noop):
        def body(state, k):
            k_mix, k_a = jax.random.split(k)
            random = jax.random.randint(k_a, (BATCH, 2), 0, jnp.array([4, 3]))
            noop = jax.random.uniform(k_mix, (BATCH, 1)) < p_noop
            state = jax.vmap(env.step)(state, jnp.where(noop, 0, random))
            return state, (state.metrics, state.info["running_length"], state.done)

        state = jax.vmap(env.reset)(jax.random.split(key, BATCH))
        return jax.lax.scan(body, state, jax.random.split(jax.random.fold_in(key, 1), LONG))[1]

    return jax.jit(run)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.0, 0.5, 0.95, 1.0]))
def test_episodes_last_at_most_500_steps_through_the_wrappers(seed, p_noop):
    metrics, running, done = jax.device_get(_long_run()(jax.random.key(seed), p_noop))
    length = metrics["episode_length"]
    assert np.all(length <= 500) and np.all(running < 500)
    ended = metrics["episode_done"]
    np.testing.assert_array_equal(ended, done)
    assert np.all(length[ended] >= 1)
    # A failed episode ended by the time limit, at exactly 500 steps.
    failed = ended & ~metrics["episode_success"]
    assert np.all(length[failed] == 500)
    if p_noop == 1.0:  # a policy that never moves never succeeds: 2 time limits per env
        assert np.all(ended.sum(0) == 2) and not np.any(metrics["episode_success"])
