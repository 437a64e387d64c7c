"""The GRU's time scan with a hand-written backward pass.

Autodiff of `lax.scan` accumulates the recurrent kernel's gradient inside the reverse scan: one
`[G, 3G]` outer-product update per time step on the sequential path. The backward pass here
carries only the hidden state's cotangent and emits each step's gate cotangents, then forms the
kernel and bias gradients after the scan as one `[G, T·B] @ [T·B, 3G]` matmul — the same
numbers to float rounding, one matmul per step fewer on the sequential path.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def _cell(hp: jax.Array, gx_t: jax.Array, kernel: jax.Array, bias: jax.Array):
    """One GRU step from the (already reset) state `hp [B, G]` → output and the gate values."""
    xr, xz, xn = jnp.split(gx_t, 3, axis=-1)
    hr, hz, hn = jnp.split(hp @ kernel + bias, 3, axis=-1)  # [B, G] each
    r = jax.nn.sigmoid(xr + hr)
    z = jax.nn.sigmoid(xz + hz)
    n = jnp.tanh(xn + r * hn)
    return (1.0 - z) * n + z * hp, (r, z, n, hn)


def _scan(hidden, gx, reset, keep, kernel, bias, unroll, with_gates):
    def step(h, inputs):
        gx_t, reset_t, keep_t = inputs
        hp = jnp.where(reset_t[:, None], jnp.zeros_like(h), h)
        out, gates = _cell(hp, gx_t, kernel, bias)
        saved = (out, hp, *gates) if with_gates else out
        return jnp.where(keep_t[:, None], out, hp), saved

    return jax.lax.scan(step, hidden, (gx, reset, keep), unroll=unroll)


@functools.partial(jax.custom_vjp, nondiff_argnums=(6,))
def gru_scan(hidden, gx, reset, keep, kernel, bias, unroll=1):
    """`(hidden [B, G], gx [T, B, 3G], reset [T, B], keep [T, B], kernel [G, 3G], bias [3G])
    -> (hidden [B, G], outputs [T, B, G])`.

    `gx` is the input projection of every step (r, z, n blocks); the state is zeroed where
    `reset` before the step and kept unchanged where `keep` is false (the output is computed
    either way). Same equations as `torch.nn.GRU`.
    """
    return _scan(hidden, gx, reset, keep, kernel, bias, unroll, with_gates=False)


def _forward(hidden, gx, reset, keep, kernel, bias, unroll):
    last, (out, *saved) = _scan(hidden, gx, reset, keep, kernel, bias, unroll, with_gates=True)
    return (last, out), (saved, reset, keep, kernel)


def _backward(unroll, residuals, cotangents):
    (hp, r, z, n, hn), reset, keep, kernel = residuals  # each [T, B, G]
    ct_last, ct_out = cotangents

    def step(dh, inputs):
        hp, r, z, n, hn, ct_out_t, reset_t, keep_t = inputs
        keep_t = keep_t[:, None]
        d_out = ct_out_t + jnp.where(keep_t, dh, 0.0)
        d_n = d_out * (1.0 - z) * (1.0 - n * n)  # through tanh
        d_r = d_n * hn * r * (1.0 - r)
        d_z = d_out * (hp - n) * z * (1.0 - z)
        d_gh = jnp.concatenate([d_r, d_z, d_n * r], axis=-1)  # [B, 3G]
        d_hp = jnp.where(keep_t, 0.0, dh) + d_out * z + d_gh @ kernel.T
        return jnp.where(reset_t[:, None], 0.0, d_hp), (d_gh, d_n)

    inputs = (hp, r, z, n, hn, ct_out, reset, keep)
    d_hidden, (d_gh, d_n) = jax.lax.scan(step, ct_last, inputs, reverse=True, unroll=unroll)
    g = d_n.shape[-1]
    d_gx = jnp.concatenate([d_gh[..., : 2 * g], d_n], axis=-1)  # r, z blocks shared; [T, B, 3G]
    d_kernel = jnp.einsum("tbg,tbk->gk", hp, d_gh)
    d_bias = d_gh.sum(axis=(0, 1))
    return d_hidden, d_gx, None, None, d_kernel, d_bias


gru_scan.defvjp(_forward, _backward)
