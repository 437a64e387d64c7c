"""The env factory, the nearby-start reduced toy task, and the config fields they add."""

import dataclasses

import jax
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig, NetworkConfig, TrainConfig
from hrl4in_jax.envs import AutoReset, Box, EpisodeStats, MultiDiscrete
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.envs.toy import ToyEnv
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.envs.toy.nearby import NearbyToyEnv, nearby_start_table
from hrl4in_jax.learners.env_factory import action_head, make_env, reset_envs
from hrl4in_jax.learners.registry import make_learner
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead


def test_make_env_wraps_the_toy_env_for_learners():
    env = make_env(EnvConfig(toy=ToyConfig(max_steps=7, global_map=True)))
    assert isinstance(env, EpisodeStats) and isinstance(env.env, AutoReset)
    assert type(env.unwrapped) is ToyEnv and env.max_steps == 7 and env.global_map
    assert type(make_env(EnvConfig(toy=ToyConfig(start_radius=2))).unwrapped) is NearbyToyEnv


def test_unknown_env_is_a_one_line_error():
    with pytest.raises(
        ValueError, match=r"env.name: expected one of toy, door, point, got 'house'"
    ):
        make_env(EnvConfig(name="house"))


def test_nearby_start_table_is_every_close_pair_in_the_right_room():
    table = nearby_start_table(2)
    dist = np.abs(table[:, 0] - table[:, 3]) + np.abs(table[:, 1] - table[:, 4])
    assert dist.min() == 1 and dist.max() == 2
    assert np.all(table[:, [1, 4]] >= 6) and np.all(table[:, [1, 4]] <= 9)
    # 9×4 room: horizontal/vertical neighbour pairs at distance 1 and 2 (plus diagonals), 4 headings
    pairs = {(r, c, tr, tc) for r, c, _, tr, tc in table}
    want = sum(
        1
        for r in range(1, 10)
        for c in range(6, 10)
        for tr in range(1, 10)
        for tc in range(6, 10)
        if 1 <= abs(r - tr) + abs(c - tc) <= 2
    )
    assert len(pairs) == want and len(table) == 4 * want


def test_nearby_env_resets_within_the_radius():
    env = NearbyToyEnv(start_radius=3, max_steps=12)
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 256))
    s = states.env_state
    dist = np.abs(np.asarray(s.row - s.target_row)) + np.abs(np.asarray(s.col - s.target_col))
    assert dist.min() >= 1 and dist.max() <= 3
    assert len(set(np.asarray(s.orientation).tolist())) == 4
    with pytest.raises(ValueError, match="start_radius: expected a positive integer"):
        NearbyToyEnv(start_radius=0)


def test_action_head_follows_the_action_spec():
    cfg = NetworkConfig(action_std_init=0.5, action_std_min=0.2)
    assert action_head(MultiDiscrete((4, 3)), cfg) == MultiDiscreteHead((4, 3))
    head = action_head(Box((2,), np.float32, np.array([-1.0, 0.0]), np.array([1.0, 4.0])), cfg)
    assert isinstance(head, GaussianHead)
    assert head.mid == (0.0, 2.0) and head.half_range == (1.0, 2.0)
    assert head.init_std == 0.5 and head.min_std == 0.2


@pytest.mark.parametrize(
    ("section", "field", "value", "message"),
    [
        ("network", "conv_kernels", (3, 0, 3), r"network.conv_kernels\[1\]: expected a positive"),
        ("network", "conv_strides", (1, 1, -2), r"network.conv_strides\[2\]: expected a positive"),
        ("network", "action_std_init", 0.0, "network.action_std_init: expected a finite number"),
        ("network", "action_std_min", -0.1, "network.action_std_min: expected a finite number"),
        ("network", "gru_unroll", 0, "network.gru_unroll: expected a positive integer"),
    ],
)
def test_added_config_fields_are_validated(section, field, value, message):
    config = TrainConfig()
    sub = dataclasses.replace(getattr(config, section), **{field: value})
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(config, **{section: sub}).validate()


@pytest.mark.parametrize(
    ("env", "message"),
    [
        (EnvConfig(toy=ToyConfig(start_radius=-1)), "env.toy.start_radius: expected a non-neg"),
        (EnvConfig(toy=ToyConfig(max_steps=0)), "env.toy.max_steps: expected a positive integer"),
        (EnvConfig(name="door", door=DoorConfig(depth_resolution=0)), "env.door.depth_resolution"),
        (EnvConfig(name="door", door=DoorConfig(reward_energy=float("nan"))), "env.door.reward_e"),
        (EnvConfig(name="door", door=DoorConfig(solver_iterations=0)), "env.door.solver_iter"),
    ],
)
def test_the_chosen_envs_section_is_validated(env, message):
    with pytest.raises(ValueError, match=message):
        TrainConfig(env=env).validate()


def test_only_the_chosen_envs_section_counts():
    TrainConfig(env=EnvConfig(name="door", toy=ToyConfig(start_radius=-1))).validate()


def _first_done_steps(config: EnvConfig, num_envs: int, steps: int) -> np.ndarray:
    """The step (1-based) at which each env's first episode ended under a no-op action."""
    env = make_env(config)
    states = reset_envs(env, config, jax.random.PRNGKey(3), num_envs)
    action = np.zeros((num_envs, *env.action_spec.shape), env.action_spec.dtype)
    step = jax.jit(jax.vmap(env.step))
    first = np.zeros(num_envs, int)
    for t in range(1, steps + 1):
        states = step(states, action)
        done = np.asarray(states.done)
        first[(first == 0) & done] = t
    return first


def test_staggered_starts_spread_the_first_time_limits_over_the_episode():
    config = EnvConfig(toy=ToyConfig(max_steps=20))
    together = _first_done_steps(config, 64, 20)
    staggered = _first_done_steps(dataclasses.replace(config, stagger_starts=True), 64, 20)
    assert set(together) == {20}  # a no-op never succeeds: every episode ends at the limit
    assert staggered.min() >= 1 and staggered.max() == 20 and len(set(staggered)) >= 10


def test_staggered_starts_change_only_the_step_counters():
    config = EnvConfig(toy=ToyConfig(max_steps=20))
    env = make_env(config)
    key = jax.random.PRNGKey(3)
    plain = reset_envs(env, config, key, 16)
    staggered = reset_envs(env, dataclasses.replace(config, stagger_starts=True), key, 16)
    counts = np.asarray(staggered.env_state.step_count)
    assert (
        np.all((counts >= 0) & (counts < 20)) and np.asarray(plain.env_state.step_count).max() == 0
    )
    same = staggered.replace(
        env_state=staggered.env_state.replace(step_count=plain.env_state.step_count)
    )
    for a, b in zip(jax.tree.leaves(same), jax.tree.leaves(plain), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("algo", ["ppo", "hrl4in"])
def test_the_learners_start_their_envs_through_the_stagger(algo):
    env = EnvConfig(toy=ToyConfig(max_steps=50), stagger_starts=True)
    network = NetworkConfig(hidden_size=8, gru_size=8, conv_features=(4, 4, 4))
    config = TrainConfig(algo=algo, env=env, network=network, num_envs=8, num_steps=4)
    state = jax.jit(make_learner(config).init)(jax.random.PRNGKey(0))
    env_state = state.env_state if algo == "ppo" else state.carry.env_state
    assert np.asarray(env_state.env_state.step_count).max() > 0
