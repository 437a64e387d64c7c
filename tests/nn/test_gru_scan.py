"""The GRU scan's hand-written backward pass against autodiff of a plain reference scan."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
from absl.testing import parameterized

from hrl4in_jax.nn.gru_scan import gru_scan

T, B, G = 7, 3, 8


def _reference(hidden, gx, reset, keep, kernel, bias):
    """The GRU equations written out again, differentiated by JAX's own scan autodiff."""

    def step(h, inputs):
        gx_t, reset_t, keep_t = inputs
        h = jnp.where(reset_t[:, None], 0.0, h)
        gh = h @ kernel + bias
        r = jax.nn.sigmoid(gx_t[:, :G] + gh[:, :G])
        z = jax.nn.sigmoid(gx_t[:, G : 2 * G] + gh[:, G : 2 * G])
        n = jnp.tanh(gx_t[:, 2 * G :] + r * gh[:, 2 * G :])
        out = (1.0 - z) * n + z * h
        return jnp.where(keep_t[:, None], out, h), out

    return jax.lax.scan(step, hidden, (gx, reset, keep))


def _inputs(seed):
    k = jax.random.split(jax.random.PRNGKey(seed), 6)
    return (
        jax.random.normal(k[0], (B, G)),
        jax.random.normal(k[1], (T, B, 3 * G)),
        jax.random.uniform(k[2], (T, B)) < 0.2,  # reset
        jax.random.uniform(k[3], (T, B)) < 0.6,  # keep
        jax.random.normal(k[4], (G, 3 * G)) / np.sqrt(G),
        0.1 * jax.random.normal(k[5], (3 * G,)),
    )


def _loss(scan, weights):
    def loss(hidden, gx, reset, keep, kernel, bias):
        last, out = scan(hidden, gx, reset, keep, kernel, bias)
        return jnp.sum(weights[0] * out) + jnp.sum(weights[1] * last**2)

    return loss


class GRUScanTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    @parameterized.parameters(1, 3)  # 3 does not divide T
    def test_outputs_and_gradients_match_autodiff_of_the_reference(self, unroll):
        args = _inputs(0)
        k1, k2 = jax.random.split(jax.random.PRNGKey(1))
        weights = (jax.random.normal(k1, (T, B, G)), jax.random.normal(k2, (B, G)))

        def ours(*a):
            return gru_scan(*a, unroll)

        argnums = (0, 1, 4, 5)
        got = self.variant(jax.value_and_grad(_loss(ours, weights), argnums))(*args)
        want = jax.value_and_grad(_loss(_reference, weights), argnums)(*args)
        np.testing.assert_allclose(got[0], want[0], rtol=1e-5)
        for g, w in zip(got[1], want[1], strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-5)

    def test_gradients_match_under_vmap(self):
        """Seeds are vmapped in training: the custom backward pass must batch too."""
        args = jax.vmap(_inputs)(jnp.arange(2))
        weights = (jnp.ones((T, B, G)), jnp.ones((B, G)))
        argnums = (0, 1, 4, 5)

        def grads(scan):
            return jax.vmap(jax.grad(_loss(scan, weights), argnums))(*args)

        for g, w in zip(grads(gru_scan), grads(_reference), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-5)
