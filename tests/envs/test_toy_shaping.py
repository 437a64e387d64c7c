"""The toy env's two optional potential shapings, off by default.

`shaped_reward=True` (the authors' form, Δφ/φ0) is compared step by step with a plain-Python
statement of the authors' bookkeeping over auto-reset episodes; `shaping_per_cell` (ours) pays
a fixed amount per cell of progress.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import toy_rules_model as model

from hrl4in_jax.envs.toy import ShapedToyState, ToyEnv, ToyState, make_state
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.envs.toy.entry import fixed_starts, make
from hrl4in_jax.envs.toy.nearby import NearbyToyEnv
from hrl4in_jax.envs.toy.solver import optimal_action
from hrl4in_jax.envs.wrappers import AutoReset

DOOR_ROW, DOOR_COL = model.DOOR
DOOR_OPEN = 5


def authors_potential(s: model.ModelState) -> int:
    """Cells and door states still to go: from the left room via the door (its cell, then the
    slides left to open it, then on to the target), from elsewhere straight, both L1."""
    if s.col < DOOR_COL:
        to_door = abs(s.row - DOOR_ROW) + abs(s.col - DOOR_COL)
        door_to_target = abs(DOOR_ROW - s.target_row) + abs(DOOR_COL - s.target_col)
        return to_door + (DOOR_OPEN - s.door) + door_to_target
    return abs(s.row - s.target_row) + abs(s.col - s.target_col)


class AuthorsShaping:
    """The authors' bookkeeping: the potential as a share of its value at the episode's start
    is remembered (1 after a reset), and each step pays how far that share fell."""

    def __init__(self, start: model.ModelState):
        self.start_potential = authors_potential(start)
        self.share = 1.0

    def pay(self, s: model.ModelState) -> float:
        share = authors_potential(s) / self.start_potential
        paid, self.share = self.share - share, share
        return paid


def as_model(s) -> model.ModelState:
    s = jax.device_get(s)
    fields = (s.row, s.col, s.orientation, s.door, s.target_row, s.target_col, s.step_count)
    return model.ModelState(*(int(x) for x in fields))


def pose(s: model.ModelState) -> tuple[int, ...]:
    return (s.row, s.col, s.o, s.door, s.target_row, s.target_col, s.n)


def rollout(env: AutoReset, key: jax.Array, steps: int, p_optimal: tuple[float, ...]):
    """A scan of `steps` auto-reset steps per entry of `p_optimal`, each action the solver's
    with that probability, else uniformly random; `refresh` between scans (cached mode: a new
    start is prepared)."""

    def body(state, k, p_optimal):
        k_pick, k_base, k_arm = jax.random.split(k, 3)
        random = jnp.stack(
            [jax.random.randint(k_base, (), 0, 4), jax.random.randint(k_arm, (), 0, 3)]
        )
        optimal = jax.random.uniform(k_pick) < p_optimal
        action = jnp.where(optimal, optimal_action(state.env_state), random)
        nxt = env.step(state, action)
        return nxt, (action, nxt.reward, nxt.terminated, nxt.truncated, nxt.env_state)

    scan = jax.jit(lambda state, keys, p: jax.lax.scan(lambda s, k: body(s, k, p), state, keys))
    key, reset_key = jax.random.split(key)
    state = env.reset(reset_key)
    first = state.env_state
    parts = []
    for k, p in zip(jax.random.split(key, len(p_optimal)), p_optimal, strict=True):
        state, part = scan(state, jax.random.split(k, steps), p)
        parts.append(jax.device_get(part))
        state = env.refresh(state)
    joined = jax.tree.map(lambda *x: np.concatenate(x), *parts)
    return first, joined


ENVS = {
    "full task": lambda: AutoReset(ToyEnv(max_steps=40, shaped_reward=True)),
    "full task, cached reset": lambda: AutoReset(
        ToyEnv(max_steps=40, shaped_reward=True), cached=True
    ),
    "nearby starts": lambda: AutoReset(NearbyToyEnv(3, max_steps=12, shaped_reward=True)),
}


@pytest.mark.parametrize("name", list(ENVS))
def test_authors_shaping_matches_their_bookkeeping_step_by_step_across_resets(name):
    env = ENVS[name]()
    first, (actions, rewards, terminated, truncated, states) = rollout(
        env, jax.random.key(3), steps=120, p_optimal=(0.9, 0.3, 0.9)
    )
    s = as_model(first)
    shaping = AuthorsShaping(s)
    assert float(first.start_potential) == shaping.start_potential
    for t, (base, arm) in enumerate(actions):
        out = model.step(s, int(base), int(arm), time_limit=env.max_steps)
        expected = out.reward + shaping.pay(s)
        np.testing.assert_allclose(rewards[t], expected, rtol=0, atol=2e-6, err_msg=f"step {t}")
        assert (bool(terminated[t]), bool(truncated[t])) == (out.terminated, out.truncated), t
        after = jax.tree.map(lambda x, t=t: x[t], states)
        if out.terminated or out.truncated:  # the env swapped the next episode's start in
            s = as_model(after)
            assert s.n == 0, t
            shaping = AuthorsShaping(s)
        else:
            assert pose(as_model(after)) == pose(s), t
        assert float(after.start_potential) == shaping.start_potential, t
    assert terminated.sum() >= 5 and truncated.sum() >= 1  # both kinds of episode end seen


def test_authors_shaping_sums_to_one_over_every_optimal_episode():
    shaped, plain = ToyEnv(shaped_reward=True), ToyEnv()
    key = jax.random.key(0)

    def episode(a, b):
        def body(carry, _):
            a, b, done, total = carry
            action = optimal_action(a.env_state)
            a, b = shaped.step(a, action), plain.step(b, action)
            total = total + jnp.where(done, 0.0, a.reward - b.reward)
            return (a, b, done | a.done, total), None

        init = (a, b, jnp.zeros((), bool), jnp.zeros((), jnp.float32))
        (a, _, done, total), _ = jax.lax.scan(body, init, None, length=23)  # optimum ≤ 23 steps
        return done & a.terminated, total

    succeeded, totals = jax.jit(jax.vmap(episode))(
        fixed_starts(shaped, key), fixed_starts(plain, key)
    )
    assert bool(succeeded.all())
    np.testing.assert_allclose(totals, 1.0, rtol=0, atol=1e-5)


def test_start_potential_of_every_start_is_the_authors_with_mean_13_44():
    states = jax.device_get(fixed_starts(ToyEnv(shaped_reward=True), jax.random.key(0)))
    phi0 = states.env_state.start_potential
    expected = [
        authors_potential(as_model(jax.tree.map(lambda x, i=i: x[i], states.env_state)))
        for i in range(phi0.shape[0])
    ]
    np.testing.assert_array_equal(phi0, expected)
    assert (phi0.min(), phi0.max(), round(float(phi0.mean()), 2)) == (6, 20, 13.44)


def test_only_the_authors_shaping_keeps_a_start_potential_in_the_state():
    key = jax.random.key(0)
    for env in (ToyEnv(), ToyEnv(shaping_per_cell=0.1)):  # no extra leaf: states as before
        state = env.reset(key).env_state
        assert type(state) is ToyState and len(jax.tree.leaves(state)) == 7
    state = ToyEnv(shaped_reward=True).reset(key).env_state
    assert type(state) is ShapedToyState and len(jax.tree.leaves(state)) == 8


def test_per_cell_shaping_pays_its_amount_per_cell_of_progress():
    plain, shaped = ToyEnv(), ToyEnv(shaping_per_cell=0.1)
    start = make_state(5, 4, 1, 2, 8)
    key = jax.random.key(0)
    a, b = plain.reset_to(start, key), shaped.reset_to(start, key)
    step_a, step_b = jax.jit(plain.step), jax.jit(shaped.step)
    total_shaping = 0.0
    while not bool(b.done):
        before = authors_potential(as_model(b.env_state))
        action = optimal_action(b.env_state)
        a, b = step_a(a, action), step_b(b, action)
        after = authors_potential(as_model(b.env_state))
        np.testing.assert_allclose(b.reward - a.reward, 0.1 * (before - after), atol=1e-6)
        total_shaping += float(b.reward - a.reward)
    assert bool(b.terminated)
    np.testing.assert_allclose(total_shaping, 0.1 * authors_potential(as_model(start)), atol=1e-5)


def test_the_config_builds_either_shaping_into_both_envs():
    env = make(ToyConfig(shaping_per_cell=0.1, start_radius=2))
    assert isinstance(env, NearbyToyEnv)
    assert (env.shaped_reward, env.shaping_per_cell) == (False, 0.1)
    env = make(ToyConfig(shaped_reward=True))
    assert (type(env), env.shaped_reward, env.shaping_per_cell) == (ToyEnv, True, 0.0)


BAD_SHAPING = {
    "both on": (
        dict(shaped_reward=True, shaping_per_cell=0.1),
        "env.toy.shaping_per_cell: expected 0 while env.toy.shaped_reward (the authors' shaping)"
        " is on, got 0.1; switch one of the two off",
    ),
    "negative": (
        dict(shaping_per_cell=-0.1),
        "env.toy.shaping_per_cell: expected a non-negative number, got -0.1",
    ),
    "not finite": (
        dict(shaping_per_cell=float("nan")),
        "env.toy.shaping_per_cell: expected a finite number, got nan",
    ),
}


@pytest.mark.parametrize("case", list(BAD_SHAPING))
def test_a_bad_shaping_is_one_line_naming_the_field(case):
    fields, message = BAD_SHAPING[case]
    with pytest.raises(ValueError) as config_error:
        ToyConfig(**fields).validate()
    assert str(config_error.value) == message
    with pytest.raises(ValueError, match="^shaping_per_cell: expected"):
        ToyEnv(**fields)
