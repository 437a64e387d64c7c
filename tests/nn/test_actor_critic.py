"""The actor-critic: the spec's orthogonal gains, head bounds, reset-before-step, replay."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.nn.actor_critic import ActorCritic, split_observations, unroll
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead, ProductHead, inverse_softplus

B, G = 3, 16


def _obs(key, with_map=False):
    k1, k2, k3 = jax.random.split(key, 3)
    obs = {"sensor": jax.random.normal(k1, (B, 4)), "aux": jax.random.normal(k2, (B, 9))}
    if with_map:
        obs["global_map"] = jax.random.uniform(k3, (B, 11, 11, 4))
    return obs


def _model(head=None):
    return ActorCritic(head=head or MultiDiscreteHead((4, 3)), hidden_size=32, gru_size=G)


def _params(model, obs):
    init = jax.jit(model.init)  # one compilation instead of many eager ops
    return init(jax.random.PRNGKey(0), model.initial_hidden(B), obs, jnp.ones(B, bool))


@pytest.fixture(scope="module")
def net():
    """One model with vector and map inputs, initialised once (initialisers compile slowly)."""
    model = _model()
    obs = _obs(jax.random.PRNGKey(1), with_map=True)
    return model, _params(model, obs), obs


def _assert_orthogonal(kernel, gain):
    w = np.asarray(kernel, np.float64).reshape(-1, kernel.shape[-1])  # [fan_in, fan_out]
    gram = w.T @ w if w.shape[0] >= w.shape[1] else w @ w.T
    np.testing.assert_allclose(gram, gain**2 * np.eye(gram.shape[0]), atol=1e-5)


def test_orthogonal_init_gains_follow_the_spec(net):
    p = net[1]["params"]
    _assert_orthogonal(p["vector_encoder"]["kernel"], 1.0)
    _assert_orthogonal(p["gru"]["input"]["kernel"], 1.0)
    _assert_orthogonal(p["gru"]["hidden_kernel"], 1.0)
    _assert_orthogonal(p["value"]["kernel"], 1.0)
    _assert_orthogonal(p["head"]["logits"]["kernel"], 0.01)
    for name in ("conv0", "conv1", "conv2", "dense"):
        _assert_orthogonal(p["spatial_encoder_global_map"][name]["kernel"], 1.0)
    biases = [
        v for path, v in jax.tree_util.tree_leaves_with_path(p) if path[-1].key.endswith("bias")
    ]
    assert biases and all(np.all(np.asarray(b) == 0) for b in biases)


def test_gaussian_head_mean_gain_std_init_and_bounds():
    head = GaussianHead(dim=4, mid=1.0, half_range=2.0, init_std=(0.2, 0.2, 0.5, 0.5), min_std=0.1)
    x = jnp.ones((B, G))
    p = head.init(jax.random.PRNGKey(0), x)
    _assert_orthogonal(p["params"]["mean"]["kernel"], 0.5)
    dist = head.apply(p, x)
    np.testing.assert_allclose(dist.std, np.broadcast_to([0.2, 0.2, 0.5, 0.5], (B, 4)), rtol=1e-6)
    far = head.apply(p, 1e4 * jax.random.normal(jax.random.PRNGKey(1), (B, G)))
    assert np.all(far.mean >= -1.0) and np.all(far.mean <= 3.0)
    floored = {"params": dict(p["params"], std_param=jnp.full((4,), -20.0))}
    np.testing.assert_allclose(head.apply(floored, x).std, 0.1)


def test_inverse_softplus_inverts_softplus():
    x = np.array([0.05, 0.33, 1.0, 5.0])
    np.testing.assert_allclose(jax.nn.softplus(inverse_softplus(x)), x, rtol=1e-6)


def test_product_head_combines_parts():
    head = ProductHead((GaussianHead(dim=4, half_range=2.0), MultiDiscreteHead((3,))))
    model = _model(head)
    obs = _obs(jax.random.PRNGKey(2))
    _, dist, _ = model.apply(_params(model, obs), model.initial_hidden(B), obs, jnp.ones(B, bool))
    action = dist.sample(jax.random.PRNGKey(3))
    assert action[0].shape == (B, 4) and action[1].shape == (B, 1)
    assert dist.log_prob(action).shape == (B,) and dist.entropy_terms().shape == (B, 5)


def test_hidden_state_is_reset_before_the_step(net):
    model, params, obs = net
    stale = jax.random.normal(jax.random.PRNGKey(5), (B, G))
    reset = jnp.array([True, False, True])
    h, dist, v = model.apply(params, stale, obs, reset)
    h0, dist0, v0 = model.apply(params, jnp.zeros((B, G)), obs, jnp.zeros(B, bool))
    np.testing.assert_array_equal(np.asarray(h)[[0, 2]], np.asarray(h0)[[0, 2]])
    np.testing.assert_array_equal(np.asarray(v)[[0, 2]], np.asarray(v0)[[0, 2]])
    assert not np.allclose(h[1], h0[1])


def _sequence(seed: int, T: int = 7):
    """`(hidden [B, G], obs {k: [T, B, ...]}, reset [T, B])` drawn from seeds seed … seed + 2."""
    obs_seq = jax.vmap(lambda k: _obs(k, with_map=True))(
        jax.random.split(jax.random.PRNGKey(seed), T)
    )
    reset = jax.random.bernoulli(jax.random.PRNGKey(seed + 1), 0.3, (T, B))
    return jax.random.normal(jax.random.PRNGKey(seed + 2), (B, G)), obs_seq, reset


def test_unroll_equals_stepping_one_step_at_a_time(net):
    model, params, _ = net
    h, obs_seq, reset = _sequence(6)
    T = reset.shape[0]
    h_end, dist, values = jax.jit(unroll, static_argnums=0)(model, params, h, obs_seq, reset)
    step = jax.jit(model.apply)
    for t in range(T):
        obs_t = {k: x[t] for k, x in obs_seq.items()}
        h, d, v = step(params, h, obs_t, reset[t])
        np.testing.assert_allclose(values[t], v, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(dist.logits[0][t], d.logits[0], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(h_end, h, rtol=1e-6, atol=1e-6)


def test_observation_ranks_other_than_vector_or_image_are_rejected():
    with pytest.raises(ValueError, match=r"obs\['bad'\]: expected shape"):
        split_observations({"bad": jnp.zeros((B,))})
    assert split_observations({"b": jnp.zeros((B, 2)), "a": jnp.zeros((B, 1, 1, 1))}) == (
        ["b"],
        ["a"],
    )


def test_gru_scan_unrolled_gives_the_same_numbers(net):
    model, params, _ = net
    h, obs_seq, reset = _sequence(9)  # 7 steps
    run = jax.jit(unroll, static_argnums=0)
    rolled = run(model, params, h, obs_seq, reset)
    unrolled = run(model.clone(gru_unroll=3), params, h, obs_seq, reset)  # 3 does not divide 7
    for a, b in zip(jax.tree.leaves(rolled), jax.tree.leaves(unrolled), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)
