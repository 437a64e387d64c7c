"""ToyEnv API behaviour: jit ≡ no-jit, vmap ≡ loop, determinism, resets, specs and checks."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import toy_rules_model as model

from hrl4in_jax.envs import AutoReset
from hrl4in_jax.envs.toy import ToyEnv, all_starts, make_state, start_from_index
from hrl4in_jax.envs.toy.starts import start_table, uniform_index

NUM_STARTS = 5184


def _actions(seed: int, count: int) -> jax.Array:
    rng = np.random.default_rng(seed)
    return jnp.asarray(np.stack([rng.integers(0, 4, count), rng.integers(0, 3, count)], -1))


def _assert_trees_equal(a, b):
    chex.assert_trees_all_equal(jax.device_get(a), jax.device_get(b))


class JitConsistencyTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_reset_and_steps_agree_with_and_without_jit(self):
        env = ToyEnv(global_map=True)
        reset = self.variant(env.reset)
        step = self.variant(env.step)
        state = reset(jax.random.key(3))
        want = env.reset(jax.random.key(3))
        _assert_trees_equal(state, want)
        for action in _actions(0, 8):
            state, want = step(state, action), jax.jit(env.step)(want, action)
            _assert_trees_equal(state, want)

    @chex.variants(with_jit=True, without_jit=True)
    def test_out_of_range_actions_are_clipped(self):
        """Documented jit behaviour: each branch is clipped to its range, energy included."""
        env = ToyEnv()
        step = self.variant(env.step)
        start = env.reset_to(make_state(5, 4, 1, 5, 6), jax.random.key(0))
        for raw, clipped in [((7, -3), (3, 0)), ((-1, 9), (0, 2)), ((2, 5), (2, 2))]:
            got = step(start, jnp.asarray(raw, jnp.int32))
            _assert_trees_equal(got, step(start, jnp.asarray(clipped, jnp.int32)))


def test_vmap_equals_a_loop():
    """A vmapped batch of episodes equals the same episodes run one by one."""
    env = ToyEnv()

    def episode(key, actions):
        def body(state, action):
            state = env.step(state, action)
            return state, state

        return jax.lax.scan(body, env.reset(key), actions)[1]

    keys = jax.random.split(jax.random.key(7), 8)
    actions = jnp.stack([_actions(i, 30) for i in range(8)])  # [N, T, 2]
    batched = jax.jit(jax.vmap(episode))(keys, actions)
    one = jax.jit(episode)
    singles = [one(k, a) for k, a in zip(keys, actions, strict=True)]
    _assert_trees_equal(batched, jax.tree.map(lambda *x: jnp.stack(x), *singles))


def test_same_key_same_episode_different_key_different_start():
    env = AutoReset(ToyEnv())

    def episode(key):
        def body(state, action):
            state = env.step(state, action)
            return state, (state.env_state, state.reward)

        return jax.lax.scan(body, env.reset(key), _actions(1, 600))[1]

    run = jax.jit(episode)
    _assert_trees_equal(run(jax.random.key(11)), run(jax.random.key(11)))
    starts = [jax.device_get(ToyEnv().reset(jax.random.key(k)).env_state) for k in range(20)]
    assert len({tuple(int(x) for x in jax.tree.leaves(s)) for s in starts}) > 15


def test_reset_is_uniform_over_the_5184_configurations():
    """Chi-square over 50 resets per configuration; the 5184 cells of the table each appear."""
    env = ToyEnv()
    per = 50
    keys = jax.random.split(jax.random.key(2024), per * NUM_STARTS)
    s = jax.jit(jax.vmap(env.reset))(keys).env_state
    assert np.all(np.asarray(s.door) == 1) and np.all(np.asarray(s.step_count) == 0)
    room_id = np.full((11, 11), -1)  # each room's cells numbered 0 … 35, row-major
    for room in (
        [c for c in model.free_cells() if c[1] < 5],
        [c for c in model.free_cells() if c[1] > 5],
    ):
        for i, (r, c) in enumerate(room):
            room_id[r, c] = i
    start_ids = room_id[np.asarray(s.row), np.asarray(s.col)]
    target_ids = room_id[np.asarray(s.target_row), np.asarray(s.target_col)]
    assert np.all(np.asarray(s.col) < 5) and np.all(np.asarray(s.target_col) > 5)
    config = (start_ids * 4 + np.asarray(s.orientation)) * 36 + target_ids
    counts = np.bincount(config, minlength=NUM_STARTS)
    assert counts.min() > 0
    chi2 = float(((counts - per) ** 2 / per).sum())
    dof = NUM_STARTS - 1
    assert abs(chi2 - dof) < 5 * np.sqrt(2 * dof), chi2  # 5 sigma of the chi-square


def test_uniform_index_preimages_differ_by_at_most_one():
    """Exact: the inputs mapping to index i are [⌈i·2³²/n⌉, ⌈(i+1)·2³²/n⌉), checked at the ends."""
    n = NUM_STARTS
    lows = np.array([-(-(i << 32) // n) for i in range(n + 1)], dtype=np.uint64)
    sizes = np.diff(lows)
    assert set(sizes.tolist()) <= {(1 << 32) // n, (1 << 32) // n + 1}
    first = uniform_index(jnp.asarray(lows[:-1].astype(np.uint32)), n)
    last = uniform_index(jnp.asarray((lows[1:] - 1).astype(np.uint32)), n)
    np.testing.assert_array_equal(first, np.arange(n))
    np.testing.assert_array_equal(last, np.arange(n))
    with pytest.raises(ValueError, match="n: expected"):
        uniform_index(jnp.uint32(0), 1 << 17)


def test_all_starts_enumerate_every_configuration_once():
    table = start_table()
    assert table.shape == (NUM_STARTS, 5)
    assert len({tuple(r) for r in table.tolist()}) == NUM_STARTS
    assert set(map(tuple, table[:, :2].tolist())) == {c for c in model.free_cells() if c[1] < 5}
    assert set(map(tuple, table[:, 3:].tolist())) == {c for c in model.free_cells() if c[1] > 5}
    s = all_starts()
    one = start_from_index(1234)
    for leaf, got in zip(jax.tree.leaves(s), jax.tree.leaves(one), strict=True):
        assert int(leaf[1234]) == int(got)


def test_specs_describe_the_observations_and_actions():
    env = ToyEnv(global_map=True)
    obs = env.reset(jax.random.key(0)).obs
    assert set(obs) == set(env.observation_spec)
    for name, spec in env.observation_spec.items():
        assert obs[name].shape == spec.shape and obs[name].dtype == spec.dtype, name
        assert spec.contains(obs[name]), name
    assert env.action_spec.nvec == (4, 3)
    assert set(ToyEnv().observation_spec) == {"sensor", "auxiliary_sensor"}


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.array([1, 1, 1]), r"action: expected shape \(2,\), got \(3,\)"),
        (np.array([[1, 1]]), r"action: expected shape \(2,\), got \(1, 2\)"),
        (np.array([1.0, 0.0]), "action: expected an integer dtype, got float64"),
        (np.array([4, 0]), r"action\[0\]: expected an integer in \[0, 3\], got 4"),
        (np.array([0, -1]), r"action\[1\]: expected an integer in \[0, 2\], got -1"),
        (np.array([3, 3]), r"action\[1\]: expected an integer in \[0, 2\], got 3"),
    ],
)
def test_checked_step_rejects_bad_actions(action, message):
    env = ToyEnv()
    state = env.reset(jax.random.key(0))
    with pytest.raises(ValueError, match=message):
        env.checked_step(state, action)
    with pytest.raises(ValueError, match=message):
        env.validate(action)


def test_checked_step_equals_step_for_valid_actions():
    env = ToyEnv()
    state = env.reset(jax.random.key(0))
    _assert_trees_equal(
        env.checked_step(state, np.array([3, 1])), env.step(state, jnp.array([3, 1]))
    )


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match="max_steps: expected a positive integer, got 0"):
        ToyEnv(max_steps=0)
