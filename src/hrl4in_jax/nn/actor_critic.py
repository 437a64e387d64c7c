"""The recurrent actor-critic of each level: encoders → GRU → value head and action head.

Vector observations (rank 1 per env) are concatenated → Dense + ReLU; each spatial observation
(rank 3 per env, HWC; uint8 images scaled from 0…255 to 0…1) → 3 convs + Dense + ReLU; all
features concatenated → GRU → a linear value head and the action head. The hidden state is
zeroed where `reset` is true *before* the step: `reset[t]` says that `obs[t]` is the first
observation of a new episode (or option).
Orthogonal init with gain 1 everywhere except the action heads (see `heads`).
"""

from __future__ import annotations

from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

from hrl4in_jax.nn.gru_scan import gru_scan

_orthogonal = nn.initializers.orthogonal
_zeros = nn.initializers.zeros


def _dense(features: int, name: str) -> nn.Dense:
    return nn.Dense(features, kernel_init=_orthogonal(1.0), bias_init=_zeros, name=name)


class GRU(nn.Module):
    """A GRU over a sequence, zeroing the hidden state where `reset` before each step.

    Same equations as `torch.nn.GRU`: r, z gates, n = tanh(W_n x + r ⊙ (U_n h + b_n)),
    h' = (1 − z) ⊙ n + z ⊙ h. The input projection of all steps is one matmul outside the time
    scan, so only `h @ U` is sequential (and its backward pass is hand-written, see `gru_scan`).
    Where `keep` is false the step's output is computed but the carried state stays as it was
    (the HL, whose state moves only at decisions). `reset_span`: no run of steps without a
    reset is longer (the LL, reset at every option start: its option length), so long replays
    run in chunks.
    `steps` (an int array): only the first so many steps run (later outputs are zeros).
    `__call__(hidden [B, G], x [T, B, D], reset [T, B], keep [T, B] | None, steps)
    -> (hidden [B, G], outputs [T, B, G])`; `unroll` steps run per iteration of the time scan.
    """

    features: int
    unroll: int = 1
    reset_span: int | None = None

    @nn.compact
    def __call__(
        self,
        hidden: jax.Array,
        x: jax.Array,
        reset: jax.Array,
        keep: jax.Array | None = None,
        steps: jax.Array | None = None,
    ) -> tuple[jax.Array, jax.Array]:
        g = self.features
        keep = jnp.ones_like(reset) if keep is None else keep
        gx = _dense(3 * g, "input")(x)  # [T, B, 3G]
        kernel = self.param("hidden_kernel", _orthogonal(1.0), (g, 3 * g))
        bias = self.param("hidden_bias", _zeros, (3 * g,))
        return gru_scan(hidden, gx, reset, keep, kernel, bias, self.unroll, self.reset_span, steps)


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


def as_float_image(x: jax.Array) -> jax.Array:
    """A spatial observation as float32; uint8 images (compact rollout storage) in [0, 1]."""
    if x.dtype == jnp.uint8:
        return x.astype(jnp.float32) / 255.0
    return x.astype(jnp.float32)


def conv_output_side(side: int, kernels: tuple[int, ...], strides: tuple[int, ...]) -> int:
    """The side of a square image after the encoder's VALID convs (< 1: nothing is left)."""
    for k, s in zip(kernels, strides, strict=True):
        side = (side - k) // s + 1
        if side < 1:
            return side
    return side


def _per_entry(encoder: nn.Module, x: jax.Array) -> jax.Array:
    """`encoder` (on `[B', ...]`) over every entry of `x [T, B, ...]` → `[T, B, F]`.

    Flattens B-major (`[B·T, ...]`), so a device's contiguous block of envs stays its own.
    """
    t, b = x.shape[:2]
    flat = jnp.swapaxes(x, 0, 1).reshape(b * t, *x.shape[2:])  # [B·T, ...]
    return jnp.swapaxes(encoder(flat).reshape(b, t, -1), 0, 1)


class ActorCritic(nn.Module):
    """The recurrent actor-critic for a batch of envs, one step or a whole sequence.

    One step: `(hidden [B, G], obs {k: [B, ...]}, reset [B]) -> (hidden, dist, value [B])`.
    A sequence (replay): `(hidden [B, G], obs {k: [T, B, ...]}, reset [T, B]) -> (hidden at the
    end, dist with leaves [T, B, ...], value [T, B])`; the encoders, the GRU's input projection
    and the heads then run on all T·B entries at once. `head` is any module mapping the GRU
    output to a distribution (see `heads`). An optional `keep` (shaped like `reset`) leaves the
    returned/carried state unchanged where false (see `GRU`); `reset_span`, a promise that
    `reset` comes at least every so many steps (the LL's option length), lets long replays run
    in chunks, and `steps` stops a replay early (see `GRU`).
    """

    head: nn.Module
    hidden_size: int = 256
    gru_size: int = 512
    conv_features: tuple[int, ...] = (32, 64, 32)
    conv_kernels: tuple[int, ...] = (3, 3, 3)
    conv_strides: tuple[int, ...] = (1, 1, 1)
    gru_unroll: int = 1
    reset_span: int | None = None

    @nn.compact
    def __call__(
        self,
        hidden: jax.Array,
        obs: dict[str, jax.Array],
        reset: jax.Array,
        keep: jax.Array | None = None,
        steps: jax.Array | None = None,
    ) -> tuple[jax.Array, Any, jax.Array]:
        sequence = reset.ndim == 2
        if not sequence:  # one step is a sequence of length 1
            obs, reset, keep = jax.tree.map(lambda x: x[None], (obs, reset, keep))
        vector, spatial = split_observations(obs, lead=2)
        features = []
        if vector:  # Dense on [T, B, ...] directly: no reshape that would mix a sharded B axis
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
            features.append(_per_entry(encoder, as_float_image(obs[k])))
        x = jnp.concatenate(features, axis=-1)  # [T, B, F]
        gru = GRU(self.gru_size, self.gru_unroll, self.reset_span, name="gru")
        hidden, out = gru(hidden, x, reset, keep, steps)  # out [T, B, G]
        if not sequence:
            out = out[0]
        value = _dense(1, "value")(out)[..., 0]
        return hidden, self.head(out), value

    def initial_hidden(self, batch: int) -> jax.Array:
        return jnp.zeros((batch, self.gru_size), jnp.float32)


def split_observations(obs: dict[str, jax.Array], lead: int = 1) -> tuple[list[str], list[str]]:
    """Sorted keys of the vector (`[*L, D]`) and spatial (`[*L, H, W, C]`) observations, for
    `lead` leading batch axes L."""
    vector, spatial = [], []
    for k in sorted(obs):
        if obs[k].ndim == lead + 1:
            vector.append(k)
        elif obs[k].ndim == lead + 3:
            spatial.append(k)
        else:
            batch = "T, batch" if lead == 2 else "batch"
            raise ValueError(
                f"obs[{k!r}]: expected shape [{batch}, dim] or [{batch}, H, W, C], "
                f"got {obs[k].shape}"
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
    keep: jax.Array | None = None,
    steps: jax.Array | None = None,
) -> tuple[jax.Array, Any, jax.Array]:
    """Replays whole sequences: `obs {k: [T, B, ...]}`, `reset [T, B]` from `hidden [B, G]`.

    Returns the final hidden state, the per-step distributions (leaves `[T, B, ...]`) and the
    values `[T, B]`: what stepping `model` one step at a time gives (to float rounding). With
    `steps`, the GRU stops after that many steps (see `GRU`).
    """
    return model.apply(params, hidden, obs, reset, keep, steps)
