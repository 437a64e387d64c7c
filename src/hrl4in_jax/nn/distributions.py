"""Action distributions as small pytrees: MultiDiscrete, diagonal Gaussian, and their product.

Each distribution is a `flax.struct.dataclass`, so it passes through `jit`, `vmap` and `scan`
and stacks along time like any array pytree. All share one interface: `sample(key)`,
`log_prob(action)` (summed over branches / dimensions), `mode()`, `entropy_terms()` (one entropy
per branch or dimension, last axis) and `entropy()` (the spec's entropy bonus: their mean, and for
a product the sum of its parts' means).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from flax import struct

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


@struct.dataclass
class MultiCategorical:
    """Independent categoricals, one per branch; `logits[i]` is `[..., nvec[i]]`."""

    logits: tuple[jax.Array, ...]

    def sample(self, key: jax.Array) -> jax.Array:
        keys = jax.random.split(key, len(self.logits))
        picks = [jax.random.categorical(k, lg) for k, lg in zip(keys, self.logits, strict=True)]
        return jnp.stack(picks, axis=-1).astype(jnp.int32)  # [..., branches]

    def mode(self) -> jax.Array:
        return jnp.stack([jnp.argmax(lg, axis=-1) for lg in self.logits], -1).astype(jnp.int32)

    def log_prob(self, action: jax.Array) -> jax.Array:
        total = 0.0
        for i, lg in enumerate(self.logits):
            logp = jax.nn.log_softmax(lg, axis=-1)
            a = action[..., i].astype(jnp.int32)
            total = total + jnp.take_along_axis(logp, a[..., None], axis=-1)[..., 0]
        return total

    def entropy_terms(self) -> jax.Array:
        def one(lg):
            logp = jax.nn.log_softmax(lg, axis=-1)
            return -jnp.sum(jnp.exp(logp) * logp, axis=-1)

        return jnp.stack([one(lg) for lg in self.logits], axis=-1)  # [..., branches]

    def entropy(self) -> jax.Array:
        return jnp.mean(self.entropy_terms(), axis=-1)


@struct.dataclass
class DiagGaussian:
    """Independent normals per dimension; `mean` and `std` are `[..., dim]` (std broadcasts)."""

    mean: jax.Array
    std: jax.Array

    def sample(self, key: jax.Array) -> jax.Array:
        noise = jax.random.normal(key, self.mean.shape, self.mean.dtype)
        return self.mean + self.std * noise

    def mode(self) -> jax.Array:
        return self.mean

    def log_prob(self, action: jax.Array) -> jax.Array:
        z = (action - self.mean) / self.std
        return jnp.sum(-0.5 * z**2 - jnp.log(self.std) - _HALF_LOG_2PI, axis=-1)

    def entropy_terms(self) -> jax.Array:
        return jnp.broadcast_to(0.5 + _HALF_LOG_2PI + jnp.log(self.std), self.mean.shape)

    def entropy(self) -> jax.Array:
        return jnp.mean(self.entropy_terms(), axis=-1)


@struct.dataclass
class Product:
    """Independent parts acting together (e.g. the HL's subgoal Gaussian and embodiment choice).

    Actions are tuples with one entry per part; log-probs add up, and so do the parts' entropies
    (each its mean over dimensions): the authors' HL bonus, mean-over-dims Gaussian entropy plus
    the selector's, not one mean over all five components.
    """

    parts: tuple

    def sample(self, key: jax.Array) -> tuple:
        keys = jax.random.split(key, len(self.parts))
        return tuple(p.sample(k) for p, k in zip(self.parts, keys, strict=True))

    def mode(self) -> tuple:
        return tuple(p.mode() for p in self.parts)

    def log_prob(self, action: tuple) -> jax.Array:
        return sum(p.log_prob(a) for p, a in zip(self.parts, action, strict=True))

    def entropy_terms(self) -> jax.Array:
        return jnp.concatenate([p.entropy_terms() for p in self.parts], axis=-1)

    def entropy(self) -> jax.Array:
        return sum(p.entropy() for p in self.parts)
