"""GAE against plain-numpy references: a step loop and an episode-by-episode computation."""

import hypothesis.strategies as st
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings

from hrl4in_jax.rl.gae import gae

GAMMA, LAM = 0.9, 0.8


def _episode_gae(rewards, values, bootstrap, gamma, lam):
    """Textbook GAE of one episode segment, given the value after its last step."""
    next_values = np.append(values[1:], bootstrap)
    deltas = rewards + gamma * next_values - values
    adv = np.zeros_like(deltas)
    acc = 0.0
    for t in reversed(range(len(deltas))):
        acc = deltas[t] + gamma * lam * acc
        adv[t] = acc
    return adv


def _reference(r, v, term, trunc, final_v, last_v, gamma, lam, timeout_terminal):
    """Cuts each env's rollout into episodes at auto-reset boundaries and runs textbook GAE."""
    T, N = r.shape
    adv = np.zeros((T, N))
    for n in range(N):
        start = 0
        for t in range(T):
            if term[t, n] or trunc[t, n] or t == T - 1:
                if term[t, n] or (trunc[t, n] and timeout_terminal):
                    boot = 0.0
                elif trunc[t, n]:
                    boot = final_v[t, n]
                else:
                    boot = last_v[n]
                seg = slice(start, t + 1)
                adv[seg, n] = _episode_gae(r[seg, n], v[seg, n], boot, gamma, lam)
                start = t + 1
    return adv


def _random_rollout(rng, T, N, p_term=0.15, p_trunc=0.15):
    term = rng.random((T, N)) < p_term
    trunc = (rng.random((T, N)) < p_trunc) & ~term
    return (
        rng.normal(size=(T, N)),
        rng.normal(size=(T, N)),
        term,
        trunc,
        rng.normal(size=(T, N)),
        rng.normal(size=N),
    )


def _gae(r, v, term, trunc, final_v, last_v, **kw):
    f32 = lambda x: jnp.asarray(x, jnp.float32)
    adv, ret = gae(
        f32(r),
        f32(v),
        jnp.asarray(term),
        jnp.asarray(trunc),
        f32(final_v),
        f32(last_v),
        gamma=GAMMA,
        lam=LAM,
        **kw,
    )
    return np.asarray(adv), np.asarray(ret)


@pytest.mark.parametrize("timeout_terminal", [False, True])
def test_gae_matches_episode_by_episode_reference(timeout_terminal):
    data = _random_rollout(np.random.default_rng(0), 40, 5)
    adv, ret = _gae(*data, timeout_terminal=timeout_terminal)
    want = _reference(*data, GAMMA, LAM, timeout_terminal)
    np.testing.assert_allclose(adv, want, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ret, want + data[1], rtol=1e-5, atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    T=st.integers(1, 12),
    timeout_terminal=st.booleans(),
)
def test_gae_reference_property(seed, T, timeout_terminal):
    data = _random_rollout(np.random.default_rng(seed), T, 3, 0.3, 0.3)
    adv, _ = _gae(*data, timeout_terminal=timeout_terminal)
    np.testing.assert_allclose(adv, _reference(*data, GAMMA, LAM, timeout_terminal), atol=1e-4)


def test_truncation_bootstraps_from_the_final_observation_value():
    # one env, two steps: the first is truncated (final obs valued 5), the second ends the rollout
    r, v = np.array([[1.0], [2.0]]), np.array([[0.5], [0.25]])
    term, trunc = np.array([[False], [False]]), np.array([[True], [False]])
    final_v, last_v = np.array([[5.0], [-9.0]]), np.array([3.0])
    adv, _ = _gae(r, v, term, trunc, final_v, last_v)
    assert adv[0, 0] == pytest.approx(1.0 + GAMMA * 5.0 - 0.5)  # not v[1] of the next episode
    assert adv[1, 0] == pytest.approx(2.0 + GAMMA * 3.0 - 0.25)
    adv_tt, _ = _gae(r, v, term, trunc, final_v, last_v, timeout_terminal=True)
    assert adv_tt[0, 0] == pytest.approx(1.0 - 0.5)


def test_termination_bootstraps_nothing_and_stops_the_trace():
    r, v = np.array([[1.0], [2.0]]), np.array([[0.5], [0.25]])
    term, trunc = np.array([[True], [False]]), np.array([[False], [False]])
    adv, _ = _gae(r, v, term, trunc, np.full((2, 1), 7.0), np.array([3.0]))
    assert adv[0, 0] == pytest.approx(0.5)


def test_undiscounted_full_trace_is_return_to_go_minus_value():
    rng = np.random.default_rng(1)
    r, v = rng.normal(size=(6, 1)), rng.normal(size=(6, 1))
    f = lambda x: jnp.asarray(x, jnp.float32)
    no = jnp.zeros((6, 1), bool)
    adv, _ = gae(f(r), f(v), no, no, f(np.zeros((6, 1))), f([2.0]), gamma=1.0, lam=1.0)
    want = np.cumsum(r[::-1, 0])[::-1] + 2.0 - v[:, 0]
    np.testing.assert_allclose(np.asarray(adv)[:, 0], want, rtol=1e-5)


def test_final_values_required_when_bootstrapping_truncation():
    z = jnp.zeros((2, 1))
    with pytest.raises(ValueError, match="final_values: required unless timeout_terminal"):
        gae(z, z, z > 0, z > 0, None, z[0], gamma=0.9, lam=0.9)
    adv, _ = gae(z, z, z > 0, z > 0, None, z[0], gamma=0.9, lam=0.9, timeout_terminal=True)
    assert adv.shape == (2, 1)
