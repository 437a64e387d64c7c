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


def _assert_same_value_and_grads(got, want):
    np.testing.assert_allclose(got[0], want[0], rtol=1e-5)
    for g, w in zip(got[1], want[1], strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-5)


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
        want = jax.jit(jax.value_and_grad(_loss(_reference, weights), argnums))(*args)
        _assert_same_value_and_grads(got, want)

    def test_gradients_match_under_vmap(self):
        """Seeds are vmapped in training: the custom backward pass must batch too."""
        args = jax.vmap(_inputs)(jnp.arange(2))
        weights = (jnp.ones((T, B, G)), jnp.ones((B, G)))
        argnums = (0, 1, 4, 5)

        def grads(scan):
            return jax.jit(jax.vmap(jax.grad(_loss(scan, weights), argnums)))(*args)

        for g, w in zip(grads(gru_scan), grads(_reference), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-5)


def _spanned_inputs(seed, steps, reset_span):
    """Inputs whose resets leave no run of steps longer than `reset_span` (the first included)."""
    hidden, _, _, _, kernel, bias = _inputs(seed)
    k = jax.random.split(jax.random.PRNGKey(seed + 100), 4)
    gx = jax.random.normal(k[0], (steps, B, 3 * G))
    run = jax.random.randint(k[1], (steps, B), 1, reset_span + 1)  # the length of each new run
    reset = np.zeros((steps, B), bool)
    for b in range(B):  # runs of random lengths 1 … reset_span, the first from step 0
        t = int(run[0, b])
        while t < steps:
            reset[t, b] = True
            t += int(run[t, b])
    keep = jax.random.uniform(k[2], (steps, B)) < 0.8
    return hidden, gx, jnp.asarray(reset), keep, kernel, bias


class ChunkedGRUScanTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    @parameterized.parameters((3, 40), (4, 32))  # 40: chunks of 12 and a 4; 32: two of 16
    def test_chunked_replay_matches_one_scan(self, reset_span, steps):
        args = _spanned_inputs(reset_span, steps, reset_span)
        k1, k2 = jax.random.split(jax.random.PRNGKey(2))
        weights = (jax.random.normal(k1, (steps, B, G)), jax.random.normal(k2, (B, G)))
        argnums = (0, 1, 4, 5)
        chunked = _loss(lambda *a: gru_scan(*a, 1, reset_span), weights)
        got = self.variant(jax.value_and_grad(chunked, argnums))(*args)
        want = jax.jit(jax.value_and_grad(_loss(_reference, weights), argnums))(*args)
        _assert_same_value_and_grads(got, want)

    def test_the_chunks_really_run_side_by_side(self):
        """Without the resets `reset_span` promises, lead-ins start from zeros: numbers differ."""
        hidden, gx, reset, keep, kernel, bias = _spanned_inputs(0, 40, 3)
        no_reset = jnp.zeros_like(reset)
        chunked = gru_scan(hidden, gx, no_reset, keep, kernel, bias, 1, 3)[1]
        serial = gru_scan(hidden, gx, no_reset, keep, kernel, bias, 1)[1]
        np.testing.assert_allclose(chunked[:12], serial[:12], rtol=1e-6)  # chunk 0 is exact
        assert np.max(np.abs(chunked[12:] - serial[12:])) > 1e-3

    def test_chunked_gradients_match_under_vmap(self):
        args = jax.tree.map(lambda *x: jnp.stack(x), *(_spanned_inputs(s, 30, 3) for s in (0, 1)))
        weights = (jnp.ones((30, B, G)), jnp.ones((B, G)))
        argnums = (0, 1, 4, 5)

        def grads(scan):
            return jax.jit(jax.vmap(jax.grad(_loss(scan, weights), argnums)))(*args)

        chunked = grads(lambda *a: gru_scan(*a, 1, 3))
        for g, w in zip(chunked, grads(_reference), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-5)


class PrefixGRUScanTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    @parameterized.parameters(0, 4)
    def test_stopping_after_steps_matches_holding_the_state_after_them(self, steps):
        hidden, gx, reset, keep, kernel, bias = _inputs(3)
        k1, k2 = jax.random.split(jax.random.PRNGKey(4))
        weights = (jax.random.normal(k1, (T, B, G)), jax.random.normal(k2, (B, G)))
        before = (jnp.arange(T) < steps)[:, None]
        held = (hidden, gx, reset & before, keep & before, kernel, bias)

        def ours(*a):
            return gru_scan(*a, steps=jnp.int32(steps))

        def reference(*a):  # the later steps hold the state; their outputs are dropped
            last, out = _reference(*a)
            return last, jnp.where(before[..., None], out, 0.0)

        argnums = (0, 1, 4, 5)
        got = self.variant(jax.value_and_grad(_loss(ours, weights), argnums))(*held)
        want = jax.jit(jax.value_and_grad(_loss(reference, weights), argnums))(*held)
        _assert_same_value_and_grads(got, want)
        # the unheld inputs give the same numbers: nothing after `steps` is read
        np.testing.assert_allclose(
            _loss(ours, weights)(hidden, gx, reset, keep, kernel, bias), got[0], rtol=1e-6
        )

    def test_each_vmapped_sequence_stops_at_its_own_steps(self):
        """Under vmap the loop runs to the largest `steps`; the others must still stop."""
        args = jax.tree.map(lambda *x: jnp.stack(x), *(_inputs(s) for s in (0, 1)))
        steps = jnp.array([2, 6], jnp.int32)
        weights = (jnp.ones((T, B, G)), jnp.ones((B, G)))
        argnums = (0, 1, 4, 5)

        def loss(*a):
            return _loss(lambda *b: gru_scan(*b, steps=a[6]), weights)(*a[:6])

        got = jax.jit(jax.vmap(jax.grad(loss, argnums)))(*args, steps)
        for s, n in enumerate((2, 6)):
            one = jax.tree.map(lambda x: x[s], args)  # noqa: B023
            want = jax.jit(jax.grad(loss, argnums))(*one, jnp.int32(n))
            for g, w in zip(got, want, strict=True):
                np.testing.assert_allclose(g[s], w, rtol=1e-5, atol=1e-6)
        _, out = jax.jit(jax.vmap(lambda *a: gru_scan(*a[:6], steps=a[6])))(*args, steps)
        assert np.all(np.asarray(out[0, 2:]) == 0.0) and np.any(np.asarray(out[1, 5]) != 0.0)

    def test_steps_and_reset_span_together_are_an_error(self):
        with self.assertRaisesRegex(ValueError, "at most one of steps and reset_span"):
            gru_scan(*_inputs(0), 1, 3, jnp.int32(2))
