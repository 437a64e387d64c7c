"""AutoReset's final observation and key chain, and EpisodeStats' metrics, by hand computation."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs import AutoReset, EpisodeStats, State
from hrl4in_jax.envs.toy import ToyEnv, make_state
from hrl4in_jax.envs.toy.rules import sensor

FORWARD, TURN_LEFT, NOOP = (3, 0), (1, 0), (0, 0)


def _at(env, row, col, o, target_row, target_col, key=0) -> State:
    """An EpisodeStats(AutoReset) state placed at a given start (reset, then the pose swapped)."""
    state = env.reset(jax.random.key(key))
    start = make_state(row, col, o, target_row, target_col)
    return state.replace(env_state=start, obs=env.unwrapped.observe(start))


def _run(env, state, actions):
    step = jax.jit(env.step)
    out = []
    for a in actions:
        state = step(state, jnp.asarray(a, jnp.int32))
        out.append(state)
    return out


def test_done_step_keeps_final_obs_and_resets_from_the_key():
    env = AutoReset(ToyEnv())
    state = _at(env, 5, 7, 2, 5, 6, key=5)  # one forward from the target
    key = state.info["key"]
    done = jax.jit(env.step)(state, jnp.asarray(FORWARD))
    assert bool(done.terminated) and not bool(done.truncated)
    assert float(done.reward) == pytest.approx(10 - 0.001)
    np.testing.assert_allclose(
        done.info["final_obs"]["sensor"], [0, 0.2, -0.9999968, -1], atol=1e-6
    )
    fresh = ToyEnv().reset(key)  # the reset consumes the pre-step key
    np.testing.assert_array_equal(done.obs["sensor"], fresh.obs["sensor"])
    assert jax.tree.map(int, done.env_state) == jax.tree.map(int, fresh.env_state)
    np.testing.assert_array_equal(
        jax.random.key_data(done.info["key"]), jax.random.key_data(fresh.info["key"])
    )


def test_not_done_step_keeps_the_env_state_and_advances_the_key():
    env = AutoReset(ToyEnv())
    state = _at(env, 3, 2, 0, 5, 6)
    out = jax.jit(env.step)(state, jnp.asarray(FORWARD))
    assert (int(out.env_state.row), int(out.env_state.col)) == (3, 3)
    np.testing.assert_array_equal(out.obs["sensor"], out.info["final_obs"]["sensor"])
    np.testing.assert_array_equal(out.obs["sensor"], sensor(out.env_state))
    assert not np.array_equal(
        jax.random.key_data(out.info["key"]), jax.random.key_data(state.info["key"])
    )


def test_auto_reset_rejects_a_reset_that_stores_its_input_key():
    class ReusesKey(ToyEnv):
        def reset(self, key):
            return super().reset(key).replace(info={"key": key})

    env = AutoReset(ReusesKey())
    state = env.reset(jax.random.key(0))
    with pytest.raises(ValueError, match=r'info\["key"\]: reset must store a key split'):
        env.step(state, jnp.asarray(NOOP))


def test_episode_stats_of_a_success_by_hand():
    """(3, 3) facing east, target (3, 6) behind the closed door: a hand-written 13-step path."""
    env = EpisodeStats(AutoReset(ToyEnv()))
    path = [(3, 0), (2, 0), (3, 0), (3, 0)]  # to (5, 4), facing south
    path += [(1, 1), (0, 1), (0, 1), (0, 1)]  # turn to the door while sliding, open it
    path += [(3, 0), (3, 0), (1, 0), (3, 0), (3, 0)]  # through the door, north to (3, 6)
    states = _run(env, _at(env, 3, 3, 0, 3, 6), path)
    energy = sum((b != 0) + (a != 0) for b, a in path)
    assert energy == 14
    last = states[-1]
    assert [bool(s.metrics["episode_done"]) for s in states] == [False] * 12 + [True]
    assert bool(last.metrics["episode_success"]) and bool(last.terminated)
    assert int(last.metrics["episode_length"]) == 13
    assert float(last.metrics["episode_return"]) == pytest.approx(10 - 0.001 * energy, abs=1e-5)
    assert float(last.info["running_return"]) == 0 and int(last.info["running_length"]) == 0
    before = states[-2]
    assert int(before.info["running_length"]) == 12
    assert float(before.info["running_return"]) == pytest.approx(-0.001 * (energy - 1), abs=1e-6)


def test_episode_stats_of_time_limits_by_hand():
    """max_steps 4: turning in place 4 steps ends in truncation, twice in a row."""
    env = EpisodeStats(AutoReset(ToyEnv(max_steps=4)))
    states = _run(env, _at(env, 2, 2, 0, 8, 8), [TURN_LEFT] * 4 + [NOOP] * 4)
    done = [bool(s.metrics["episode_done"]) for s in states]
    assert done == [False, False, False, True] * 2
    first, second = states[3], states[7]
    assert bool(first.truncated) and not bool(first.terminated)
    assert not bool(first.metrics["episode_success"])
    assert int(first.metrics["episode_length"]) == 4
    assert float(first.metrics["episode_return"]) == pytest.approx(-0.004, abs=1e-6)
    assert float(states[5].metrics["episode_return"]) == pytest.approx(-0.004, abs=1e-6)
    assert int(second.metrics["episode_length"]) == 4
    assert float(second.metrics["episode_return"]) == 0.0
    assert int(second.env_state.step_count) == 0 and int(states[6].env_state.step_count) == 3


def _arrays(tree):
    """A pytree's leaves as numpy arrays, PRNG keys as their key data."""

    def plain(x):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            return np.asarray(jax.random.key_data(x))
        return np.asarray(x)

    return [plain(x) for x in jax.tree.leaves(tree)]


def _assert_bitwise_equal(a, b):
    for got, want in zip(_arrays(a), _arrays(b), strict=True):
        np.testing.assert_array_equal(got, want)


def _old_auto_reset_step(env, state, action):
    """AutoReset.step before the cached mode existed: the default mode's reference."""
    inner = state.replace(info={k: v for k, v in state.info.items() if k != "final_obs"})
    stepped = env.step(inner, action)
    fresh = env.reset(stepped.info["key"])
    pick = functools.partial(jax.tree.map, lambda a, b: jnp.where(stepped.done, a, b))
    return stepped.replace(
        env_state=pick(fresh.env_state, stepped.env_state),
        obs=pick(fresh.obs, stepped.obs),
        info=dict(stepped.info, key=fresh.info["key"], final_obs=stepped.obs),
    )


def test_default_mode_is_bitwise_the_old_auto_reset_and_refresh_is_the_identity():
    toy = ToyEnv(max_steps=3)  # a truncation every third step
    env = AutoReset(toy)
    state = ref = env.reset(jax.random.key(3))
    assert "next_start" not in state.info and env.refresh(state) is state
    step, old = jax.jit(env.step), jax.jit(functools.partial(_old_auto_reset_step, toy))
    for action in jax.random.randint(jax.random.key(4), (10, 2), 0, 4):
        state, ref = step(state, action), old(ref, action)
        _assert_bitwise_equal(state, ref)


def test_cached_mode_restarts_from_the_prepared_start_and_refresh_advances_the_key():
    toy = ToyEnv(max_steps=2)  # a truncation every second step
    env = AutoReset(toy, cached=True)
    state = env.reset(jax.random.key(6))
    first = toy.reset(jax.random.key(6))
    prepared = toy.reset(first.info["key"])  # the reset prepares the next start right away
    _assert_bitwise_equal(state.obs, first.obs)
    _assert_bitwise_equal(state.info["next_start"].env_state, prepared.env_state)
    _assert_bitwise_equal(state.info["key"], prepared.info["key"])

    step = jax.jit(env.step)
    states = []
    for action in [TURN_LEFT] * 4:
        states.append(step(states[-1] if states else state, jnp.asarray(action)))
    for done in (states[1], states[3]):  # both episodes restart from the same prepared start
        assert bool(done.truncated)
        _assert_bitwise_equal(done.env_state, prepared.env_state)
        _assert_bitwise_equal(done.obs, prepared.obs)
    turn = jnp.asarray(TURN_LEFT)
    for done, start in ((states[1], first), (states[3], prepared)):  # each episode's last obs
        _assert_bitwise_equal(done.info["final_obs"], toy.step(toy.step(start, turn), turn).obs)
    for s in states:  # steps consume no key
        _assert_bitwise_equal(s.info["key"], state.info["key"])

    refreshed = jax.jit(env.refresh)(states[3])
    fresh = toy.reset(state.info["key"])
    _assert_bitwise_equal(refreshed.info["next_start"].env_state, fresh.env_state)
    _assert_bitwise_equal(refreshed.info["key"], fresh.info["key"])
    _assert_bitwise_equal(refreshed.replace(info={}), states[3].replace(info={}))


def test_refresh_passes_through_episode_stats():
    env = EpisodeStats(AutoReset(ToyEnv(), cached=True))
    state = jax.jit(env.step)(env.reset(jax.random.key(8)), jnp.asarray(FORWARD))
    refreshed = env.refresh(state)
    assert float(refreshed.info["running_length"]) == 1
    assert set(refreshed.info) == set(state.info)
    assert not np.array_equal(*_arrays((refreshed.info["key"], state.info["key"])))


def test_restart_ends_the_episode_as_a_truncation_from_the_key_chain():
    toy = ToyEnv()
    env = AutoReset(toy)
    state = jax.jit(env.step)(_at(env, 3, 2, 0, 5, 6), jnp.asarray(FORWARD))
    restart = jax.jit(env.restart)
    cut = restart(state, jnp.bool_(True))
    fresh = toy.reset(state.info["key"])
    assert bool(cut.truncated) and not bool(cut.terminated)
    _assert_bitwise_equal(cut.env_state, fresh.env_state)
    _assert_bitwise_equal(cut.obs, fresh.obs)
    _assert_bitwise_equal(cut.info["final_obs"], state.obs)  # what the episode ended on
    _assert_bitwise_equal(cut.info["key"], fresh.info["key"])
    kept = restart(state, jnp.bool_(False))
    assert not bool(kept.truncated)
    _assert_bitwise_equal((kept.env_state, kept.obs), (state.env_state, state.obs))


def test_restart_leaves_a_step_that_ended_its_episode_and_swaps_a_cached_start_in():
    toy = ToyEnv(max_steps=1)
    env = AutoReset(toy, cached=True)
    state = env.reset(jax.random.key(9))
    done = jax.jit(env.step)(state, jnp.asarray(TURN_LEFT))  # truncated, restarted already
    again = jax.jit(env.restart)(done, jnp.bool_(True))
    _assert_bitwise_equal(again, done)
    cut = jax.jit(env.restart)(state, jnp.bool_(True))
    _assert_bitwise_equal(cut.env_state, state.info["next_start"].env_state)
    _assert_bitwise_equal(cut.info["key"], state.info["key"])  # a cached restart takes no key


def test_episode_stats_records_a_restarted_episode():
    env = EpisodeStats(AutoReset(ToyEnv()))
    states = _run(env, _at(env, 3, 2, 0, 5, 6), [TURN_LEFT, TURN_LEFT])
    cut = jax.jit(env.restart)(states[-1], jnp.bool_(True))
    assert bool(cut.metrics["episode_done"]) and bool(cut.truncated)
    assert int(cut.metrics["episode_length"]) == 2 and not bool(cut.metrics["episode_success"])
    assert float(cut.metrics["episode_return"]) == pytest.approx(
        float(states[-1].info["running_return"])
    )
    assert float(cut.info["running_return"]) == 0 and int(cut.info["running_length"]) == 0
    kept = jax.jit(env.restart)(states[-1], jnp.bool_(False))
    assert not bool(kept.metrics["episode_done"]) and int(kept.info["running_length"]) == 2
