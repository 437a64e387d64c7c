"""The recurrent actor-critic of each level: encoders → GRU → value head and action head.

Vector observations (rank 1 per env) are concatenated → Dense + ReLU; each spatial observation
(rank 3 per env, HWC) → 3 convs + Dense + ReLU; all features concatenated → GRU → a linear
value head and the action head. The hidden state is zeroed where `reset` is true *before* the
step: `reset[t]` says that `obs[t]` is the first observation of a new episode (or option).
Orthogonal init with gain 1 everywhere except the action heads (see `heads`).
"""

from __future__ import annotations

from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

_orthogonal = nn.initializers.orthogonal
_zeros = nn.initializers.zeros


def _dense(features: int, name: str) -> nn.Dense:
    return nn.Dense(features, kernel_init=_orthogonal(1.0), bias_init=_zeros, name=name)


class GRU(nn.Module):
    """A GRU cell with the input and hidden projections each fused into one matmul.

    Same equations as `torch.nn.GRU`: r, z gates, n = tanh(W_n x + r ⊙ (U_n h + b_n)),
    h' = (1 − z) ⊙ n + z ⊙ h.
    """

    features: int

    @nn.compact
    def __call__(self, hidden: jax.Array, x: jax.Array) -> jax.Array:
        gx = _dense(3 * self.features, "input")(x)  # [B, 3H]
        gh = _dense(3 * self.features, "hidden")(hidden)  # [B, 3H]
        xr, xz, xn = jnp.split(gx, 3, axis=-1)
        hr, hz, hn = jnp.split(gh, 3, axis=-1)
        r = jax.nn.sigmoid(xr + hr)
        z = jax.nn.sigmoid(xz + hz)
        n = jnp.tanh(xn + r * hn)
        return (1.0 - z) * n + z * hidden


class SpatialEncoder(nn.Module):
    """3 VALID convs with ReLU → flatten → Dense + ReLU, for a `[B, H, W, C]` input."""

    hidden_size: int
    features: tuple[int, ...]
    kernels: tuple[int, ...]
    strides: tuple[int, ...]

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for i, (f, k, s) in enumerate(zip(self.features, self.kernels, self.strides, strict=True)):
            x = nn.Conv(
                f,
                (k, k),
                strides=(s, s),
                padding="VALID",
                kernel_init=_orthogonal(1.0),
                bias_init=_zeros,
                name=f"conv{i}",
            )(x)
            x = nn.relu(x)
        x = x.reshape(x.shape[0], -1)  # [B, H'·W'·C']
        return nn.relu(_dense(self.hidden_size, "dense")(x))


class ActorCritic(nn.Module):
    """One step of the recurrent actor-critic for a batch of envs.

    `__call__(hidden [B, G], obs {k: [B, ...]}, reset [B]) -> (hidden [B, G], dist, value [B])`.
    `head` is any module mapping the GRU output to a distribution (see `heads`).
    """

    head: nn.Module
    hidden_size: int = 256
    gru_size: int = 512
    conv_features: tuple[int, ...] = (32, 64, 32)
    conv_kernels: tuple[int, ...] = (3, 3, 3)
    conv_strides: tuple[int, ...] = (1, 1, 1)

    @nn.compact
    def __call__(
        self, hidden: jax.Array, obs: dict[str, jax.Array], reset: jax.Array
    ) -> tuple[jax.Array, Any, jax.Array]:
        vector, spatial = split_observations(obs)
        features = []
        if vector:
            x = jnp.concatenate([obs[k].astype(jnp.float32) for k in vector], axis=-1)
            features.append(nn.relu(_dense(self.hidden_size, "vector_encoder")(x)))
        for k in spatial:
            encoder = SpatialEncoder(
                self.hidden_size,
                self.conv_features,
                self.conv_kernels,
                self.conv_strides,
                name=f"spatial_encoder_{k}",
            )
            features.append(encoder(obs[k].astype(jnp.float32)))
        x = jnp.concatenate(features, axis=-1)
        hidden = jnp.where(reset[:, None], jnp.zeros_like(hidden), hidden)
        hidden = GRU(self.gru_size, name="gru")(hidden, x)
        value = _dense(1, "value")(hidden)[:, 0]
        return hidden, self.head(hidden), value

    def initial_hidden(self, batch: int) -> jax.Array:
        return jnp.zeros((batch, self.gru_size), jnp.float32)


def split_observations(obs: dict[str, jax.Array]) -> tuple[list[str], list[str]]:
    """Sorted keys of the vector (`[B, D]`) and spatial (`[B, H, W, C]`) observations."""
    vector, spatial = [], []
    for k in sorted(obs):
        if obs[k].ndim == 2:
            vector.append(k)
        elif obs[k].ndim == 4:
            spatial.append(k)
        else:
            raise ValueError(
                f"obs[{k!r}]: expected shape [batch, dim] or [batch, H, W, C], got {obs[k].shape}"
            )
    if not vector and not spatial:
        raise ValueError("obs: expected at least one observation entry, got none")
    return vector, spatial


def unroll(
    model: ActorCritic,
    params: Any,
    hidden: jax.Array,
    obs: dict[str, jax.Array],
    reset: jax.Array,
) -> tuple[jax.Array, Any, jax.Array]:
    """Replays whole sequences: `obs {k: [T, B, ...]}`, `reset [T, B]` from `hidden [B, G]`.

    Returns the final hidden state, the per-step distributions (leaves `[T, B, ...]`) and the
    values `[T, B]`: exactly what stepping `model` one step at a time gives.
    """

    def step(h, inputs):
        o, r = inputs
        h, dist, value = model.apply(params, h, o, r)
        return h, (dist, value)

    hidden, (dist, value) = jax.lax.scan(step, hidden, (obs, reset))
    return hidden, dist, value
