"""Action heads: features → a distribution, with the spec's orthogonal initialisation.

MultiDiscrete heads start near-uniform (gain 0.01); the Gaussian mean is bounded by tanh
(gain 0.5) and its state-independent std is `max(softplus(b), min_std)` with `b` starting at
`softplus⁻¹(init_std)`. Samples are not clipped. A scheduled Gaussian also multiplies its std by
a `std_scale` that the learner sets (variable collection `schedule`; no gradient reaches it).
"""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.nn.distributions import DiagGaussian, MultiCategorical, Product

CATEGORICAL_GAIN = 0.01
GAUSSIAN_MEAN_GAIN = 0.5
SCHEDULE = "schedule"


def inverse_softplus(x: np.ndarray) -> np.ndarray:
    """The `b` with softplus(b) = x, for x > 0."""
    x = np.asarray(x, np.float64)
    return x + np.log(-np.expm1(-x))


class MultiDiscreteHead(nn.Module):
    """One categorical per branch; branch i has `nvec[i]` choices."""

    nvec: tuple[int, ...]

    @nn.compact
    def __call__(self, x: jax.Array) -> MultiCategorical:
        logits = nn.Dense(
            sum(self.nvec),
            kernel_init=nn.initializers.orthogonal(CATEGORICAL_GAIN),
            bias_init=nn.initializers.zeros,
            name="logits",
        )(x)
        splits = np.cumsum(self.nvec)[:-1].tolist()
        return MultiCategorical(tuple(jnp.split(logits, splits, axis=-1)))


class GaussianHead(nn.Module):
    """Diagonal Gaussian: mean = mid + half_range·tanh(Dense(x)), std = max(softplus(b), min_std).

    `mid`, `half_range`, `init_std` and `min_std` are scalars or one value per dimension. With
    `scheduled`, std is further multiplied by the `schedule` collection's `std_scale` (init 1).
    """

    dim: int
    mid: float | Sequence[float] = 0.0
    half_range: float | Sequence[float] = 1.0
    init_std: float | Sequence[float] = 1.0
    min_std: float | Sequence[float] = 0.0
    scheduled: bool = False

    @nn.compact
    def __call__(self, x: jax.Array) -> DiagGaussian:
        pre = nn.Dense(
            self.dim,
            kernel_init=nn.initializers.orthogonal(GAUSSIAN_MEAN_GAIN),
            bias_init=nn.initializers.zeros,
            name="mean",
        )(x)
        per_dim = lambda v: jnp.broadcast_to(jnp.asarray(v, jnp.float32), (self.dim,))
        mean = per_dim(self.mid) + per_dim(self.half_range) * jnp.tanh(pre)
        b_init = inverse_softplus(np.broadcast_to(self.init_std, (self.dim,)))
        b = self.param("std_param", lambda _: jnp.asarray(b_init, jnp.float32))
        std = jnp.maximum(jax.nn.softplus(b), per_dim(self.min_std))
        if self.scheduled:
            scale = self.variable(SCHEDULE, "std_scale", lambda: jnp.ones((), jnp.float32))
            std = std * jax.lax.stop_gradient(scale.value)
        return DiagGaussian(mean, jnp.broadcast_to(std, mean.shape))


class ProductHead(nn.Module):
    """Several heads on the same features, e.g. the HL's subgoal and embodiment selector."""

    heads: tuple[nn.Module, ...]

    def __call__(self, x: jax.Array) -> Product:
        return Product(tuple(h(x) for h in self.heads))


def with_std_scale(variables: dict, scale: jax.Array) -> dict:
    """`variables` with every scheduled Gaussian's `std_scale` set to `scale`.

    The scale lives beside the parameters so that rollouts, losses, checkpoints and evaluations
    all see the value the learner set; its gradient is zero, so Adam leaves it exactly as set.
    """
    scales = jax.tree.map(lambda x: jnp.full_like(x, scale), variables[SCHEDULE])
    return {**variables, SCHEDULE: scales}
