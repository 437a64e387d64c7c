"""Distributions against scipy/numpy formulas: log-probs, entropies, sampling frequencies."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import special, stats

from hrl4in_jax.nn.distributions import DiagGaussian, MultiCategorical, Product

RNG = np.random.default_rng(0)


def _logits(batch, nvec):
    return tuple(RNG.normal(size=(batch, n)).astype(np.float32) * 2 for n in nvec)


def test_multicategorical_log_prob_sums_branches_and_entropy_averages_them():
    nvec = (4, 3)
    logits = _logits(5, nvec)
    action = np.stack([RNG.integers(0, n, size=5) for n in nvec], axis=-1)
    dist = MultiCategorical(tuple(jnp.asarray(lg) for lg in logits))
    want_lp = sum(
        special.log_softmax(lg, axis=-1)[np.arange(5), action[:, i]] for i, lg in enumerate(logits)
    )
    want_ent = np.mean([stats.entropy(special.softmax(lg, axis=-1), axis=-1) for lg in logits], 0)
    np.testing.assert_allclose(dist.log_prob(jnp.asarray(action)), want_lp, rtol=1e-5)
    np.testing.assert_allclose(dist.entropy(), want_ent, rtol=1e-5)
    assert dist.entropy_terms().shape == (5, 2)
    np.testing.assert_array_equal(dist.mode(), np.stack([lg.argmax(-1) for lg in logits], -1))


def test_multicategorical_sample_frequencies_follow_softmax():
    logits = (jnp.asarray([0.0, 1.0, 2.0, -1.0]), jnp.asarray([0.5, -0.5, 0.0]))
    dist = MultiCategorical(tuple(jnp.broadcast_to(lg, (20000, lg.shape[0])) for lg in logits))
    sample = np.asarray(dist.sample(jax.random.PRNGKey(0)))
    assert sample.dtype == np.int32 and sample.shape == (20000, 2)
    for i, lg in enumerate(logits):
        freq = np.bincount(sample[:, i], minlength=lg.shape[0]) / 20000
        np.testing.assert_allclose(freq, special.softmax(np.asarray(lg)), atol=0.015)


def test_diag_gaussian_log_prob_and_entropy_match_scipy():
    mean = RNG.normal(size=(6, 3)).astype(np.float32)
    std = np.exp(RNG.normal(size=(6, 3))).astype(np.float32)
    x = RNG.normal(size=(6, 3)).astype(np.float32) * 2
    dist = DiagGaussian(jnp.asarray(mean), jnp.asarray(std))
    want_lp = stats.norm.logpdf(x, mean, std).sum(-1)
    np.testing.assert_allclose(dist.log_prob(jnp.asarray(x)), want_lp, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(dist.entropy(), stats.norm.entropy(0, std).mean(-1), rtol=1e-5)


def test_diag_gaussian_samples_are_unclipped_normals():
    dist = DiagGaussian(jnp.full((50000, 2), 0.9), jnp.asarray([0.5, 2.0]))
    x = np.asarray(dist.sample(jax.random.PRNGKey(1)))
    np.testing.assert_allclose(x.mean(0), [0.9, 0.9], atol=0.03)
    np.testing.assert_allclose(x.std(0), [0.5, 2.0], rtol=0.02)
    assert x.max() > 1.0  # not clipped to any range


def test_product_adds_log_probs_and_the_parts_entropies():
    """The authors' HL bonus: the Gaussian's mean over dims plus the selector's entropy."""
    std = np.asarray([0.3, 0.3, 0.5, 0.5])
    gauss = DiagGaussian(jnp.zeros((2, 4)), jnp.broadcast_to(jnp.asarray(std), (2, 4)))
    logits = np.asarray([0.0, 1.0, 2.0])
    cat = MultiCategorical((jnp.asarray([logits] * 2),))
    dist = Product((gauss, cat))
    action = dist.sample(jax.random.PRNGKey(2))
    np.testing.assert_allclose(
        dist.log_prob(action), gauss.log_prob(action[0]) + cat.log_prob(action[1]), rtol=1e-6
    )
    want = stats.norm.entropy(0, std).mean() + stats.entropy(special.softmax(logits))
    np.testing.assert_allclose(dist.entropy(), [want, want], rtol=1e-6)


@pytest.mark.parametrize(
    "make",
    [
        lambda: MultiCategorical((jnp.zeros((3, 4)),)),
        lambda: DiagGaussian(jnp.zeros((3, 2)), jnp.ones((3, 2))),
    ],
)
def test_distributions_are_pytrees_that_pass_through_jit(make):
    dist = make()
    out = jax.jit(lambda d: d)(dist)
    assert type(out) is type(dist)
    np.testing.assert_allclose(out.entropy(), dist.entropy())
