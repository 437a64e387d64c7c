"""The GRU's time scan with a hand-written backward pass, and two faster schedules of it.

Autodiff of `lax.scan` accumulates the recurrent kernel's gradient inside the reverse scan: one
`[G, 3G]` outer-product update per time step on the sequential path. The backward pass here
carries only the hidden state's cotangent and emits each step's gate cotangents, then forms the
kernel and bias gradients after the scan as one `[G, T·B] @ [T·B, 3G]` matmul — the same
numbers to float rounding, one matmul per step fewer on the sequential path.

Chunks (`reset_span`). When the state is known to be zeroed at least every S = `reset_span`
steps, no step depends on more than the S − 1 before it. (The HRL4IN low level resets at every
option start, so for it S is the option length, `hrl.option_len`.) A long sequence is then
replayed as `⌈T/L⌉` chunks of `L = 4·S` steps side by side, each led in by the S − 1 steps
before it (and, backwards, by the S − 1 after it): `L + S − 1` sequential steps of a
`⌈T/L⌉`-times wider product instead of `T`, the same numbers to float rounding, since every
lead-in passes a reset before it reaches its chunk.

Prefix (`steps`). When only the first `steps` steps matter (the HRL4IN high level's decisions,
packed to the front), a while loop stops there instead of running all `T`.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from jax.custom_batching import custom_vmap

CHUNK_SPANS = 4  # chunk length in reset spans: lead-ins cost at most a quarter more work


def _cell(hp: jax.Array, gx_t: jax.Array, kernel: jax.Array, bias: jax.Array):
    """One GRU step from the (already reset) state `hp [B, G]` → output and the gate values."""
    xr, xz, xn = jnp.split(gx_t, 3, axis=-1)
    hr, hz, hn = jnp.split(hp @ kernel + bias, 3, axis=-1)  # [B, G] each
    r = jax.nn.sigmoid(xr + hr)
    z = jax.nn.sigmoid(xz + hz)
    n = jnp.tanh(xn + r * hn)
    return (1.0 - z) * n + z * hp, (r, z, n, hn)


def _step(kernel, bias, with_gates, h, inputs):
    """One forward step → (next state, the output [and what the backward pass needs])."""
    gx_t, reset_t, keep_t = inputs
    hp = jnp.where(reset_t[:, None], jnp.zeros_like(h), h)
    out, gates = _cell(hp, gx_t, kernel, bias)
    saved = (out, hp, *gates) if with_gates else out
    return jnp.where(keep_t[:, None], out, hp), saved


def _reverse_step(kernel, dh, inputs):
    """One backward step → (the state's cotangent before it, (d_gh [B, 3G], d_n [B, G]))."""
    hp, r, z, n, hn, ct_out_t, reset_t, keep_t = inputs
    keep_t = keep_t[:, None]
    d_out = ct_out_t + jnp.where(keep_t, dh, 0.0)
    d_n = d_out * (1.0 - z) * (1.0 - n * n)  # through tanh
    d_r = d_n * hn * r * (1.0 - r)
    d_z = d_out * (hp - n) * z * (1.0 - z)
    d_gh = jnp.concatenate([d_r, d_z, d_n * r], axis=-1)  # [B, 3G]
    d_hp = jnp.where(keep_t, 0.0, dh) + d_out * z + d_gh @ kernel.T
    return jnp.where(reset_t[:, None], 0.0, d_hp), (d_gh, d_n)


def _scan(hidden, gx, reset, keep, kernel, bias, unroll, with_gates):
    step = functools.partial(_step, kernel, bias, with_gates)
    return jax.lax.scan(step, hidden, (gx, reset, keep), unroll=unroll)


def _reverse_scan(ct_last, saved, ct_out, reset, keep, kernel, unroll):
    """The backward scan: `(d_hidden [B, G], d_gh [T, B, 3G], d_n [T, B, G])`."""
    step = functools.partial(_reverse_step, kernel)
    inputs = (*saved, ct_out, reset, keep)
    d_hidden, (d_gh, d_n) = jax.lax.scan(step, ct_last, inputs, reverse=True, unroll=unroll)
    return d_hidden, d_gh, d_n


# --- chunks ---


def _chunk_length(steps: int, reset_span: int | None) -> int | None:
    """The chunk length for a `steps`-long replay, or None where one scan is as short."""
    if reset_span is None or steps < 2 * CHUNK_SPANS * reset_span:
        return None
    return CHUNK_SPANS * reset_span


def _num_chunks(steps: int, length: int) -> int:
    """C = ⌈T/L⌉: the last chunk may run past the sequence's end."""
    return -(-steps // length)


def _windows(x: jax.Array, length: int, before: int, after: int) -> jax.Array:
    """`x [T, B, ...]` → `[before + L + after, C·B, ...]`: chunk c's steps `cL − before …
    cL + L + after − 1`, zero (False) outside the sequence, C = ⌈T/L⌉."""
    steps = x.shape[0]
    chunks = _num_chunks(steps, length)
    pad = [(before, chunks * length - steps + after)] + [(0, 0)] * (x.ndim - 1)
    padded = jnp.pad(x, pad)
    index = jnp.arange(before + length + after)[:, None] + length * jnp.arange(chunks)
    w = padded[index]  # [before + L + after, C, B, ...]
    return w.reshape(w.shape[0], chunks * w.shape[2], *w.shape[3:])


def _unwindow(w: jax.Array, steps: int, length: int, start: int) -> jax.Array:
    """Window rows `start … start + L − 1` of every chunk, back in sequence order `[T, B, ...]`."""
    chunks = _num_chunks(steps, length)
    core = w[start : start + length].reshape(length, chunks, -1, *w.shape[2:])  # [L, C, B, ...]
    return jnp.swapaxes(core, 0, 1).reshape(chunks * length, *core.shape[2:])[:steps]


def _in_chunk(x: jax.Array, chunks: int, first: bool) -> jax.Array:
    """`x [B, G]` in the first (or last) chunk's rows, zeros in the others: `[C·B, G]`."""
    rest = jnp.zeros((chunks - 1, *x.shape), x.dtype)
    rows = [x[None], rest] if first else [rest, x[None]]
    return jnp.concatenate(rows).reshape(-1, x.shape[-1])


def _scan_chunked(hidden, gx, reset, keep, kernel, bias, unroll, with_gates, length, lead):
    """`_scan`'s results, computed as side-by-side chunks."""
    steps, batch = reset.shape
    chunks = _num_chunks(steps, length)
    win = functools.partial(_windows, length=length, before=lead, after=0)
    h0 = _in_chunk(hidden, chunks, first=True)
    last, saved = _scan(h0, win(gx), win(reset), win(keep), kernel, bias, unroll, with_gates)
    last = last.reshape(chunks, batch, -1)[-1]  # padding after T keeps the state
    return last, jax.tree.map(lambda s: _unwindow(s, steps, length, lead), saved)


def _reverse_chunked(ct_last, saved, ct_out, reset, keep, kernel, unroll, length, lead):
    """`_reverse_scan`'s results, computed as side-by-side chunks."""
    steps, batch = reset.shape
    chunks = _num_chunks(steps, length)
    win = functools.partial(_windows, length=length, before=0, after=lead)
    ct0 = _in_chunk(ct_last, chunks, first=False)
    inputs = [win(x) for x in (*saved, ct_out, reset, keep)]
    d_hidden, d_gh, d_n = _reverse_scan(ct0, inputs[:5], *inputs[5:], kernel, unroll)
    d_hidden = d_hidden.reshape(chunks, batch, -1)[0]
    return d_hidden, _unwindow(d_gh, steps, length, 0), _unwindow(d_n, steps, length, 0)


# --- prefix ---


@custom_vmap
def _loop_bound(steps: jax.Array) -> jax.Array:
    """`steps`; under `vmap`, their largest, unbatched, so the loop index stays a plain scalar
    (a batched index would make every step's reads and writes gathers and scatters)."""
    return steps


@_loop_bound.def_vmap
def _loop_bound_vmap(axis_size, in_batched, steps):
    del axis_size
    return (jnp.max(steps, axis=0) if in_batched[0] else steps), False


def _scan_prefix(hidden, gx, reset, keep, kernel, bias, with_gates, steps):
    """`_scan`'s results where steps from `steps` on leave the state and output zeros."""
    step = functools.partial(_step, kernel, bias, with_gates)

    def body(t, carry):
        h, saved = carry
        h_next, new = step(h, (gx[t], reset[t], keep[t]))
        active = t < steps
        put = lambda s, v: s.at[t].set(jnp.where(active, v, 0.0))  # noqa: E731
        return jnp.where(active, h_next, h), jax.tree.map(put, saved, new)

    zeros = jnp.zeros(reset.shape + hidden.shape[-1:], hidden.dtype)  # [T, B, G]
    saved = (zeros,) * 6 if with_gates else zeros
    return jax.lax.fori_loop(0, _loop_bound(steps), body, (hidden, saved))


def _reverse_prefix(ct_last, saved, ct_out, reset, keep, kernel, steps):
    """`_reverse_scan`'s results for `_scan_prefix`."""
    bound = _loop_bound(steps)

    def body(i, carry):
        dh, d_gh, d_n = carry
        t = bound - 1 - i
        inputs = tuple(x[t] for x in (*saved, ct_out, reset, keep))
        dh_prev, (g, n) = _reverse_step(kernel, dh, inputs)
        active = t < steps
        d_gh = d_gh.at[t].set(jnp.where(active, g, 0.0))
        return jnp.where(active, dh_prev, dh), d_gh, d_n.at[t].set(jnp.where(active, n, 0.0))

    d_gh = jnp.zeros(reset.shape + kernel.shape[-1:], kernel.dtype)  # [T, B, 3G]
    d_n = jnp.zeros(reset.shape + kernel.shape[:1], kernel.dtype)  # [T, B, G]
    return jax.lax.fori_loop(0, bound, body, (ct_last, d_gh, d_n))


# --- the scan ---


def _forward_any(hidden, gx, reset, keep, kernel, bias, steps, unroll, reset_span, with_gates):
    """The forward pass on the schedule the arguments allow."""
    if steps is not None and reset_span is not None:
        raise ValueError("gru_scan: expected at most one of steps and reset_span, got both")
    if steps is not None:
        return _scan_prefix(hidden, gx, reset, keep, kernel, bias, with_gates, steps)
    length = _chunk_length(gx.shape[0], reset_span)
    if length is not None:
        args = (unroll, with_gates, length, reset_span - 1)
        return _scan_chunked(hidden, gx, reset, keep, kernel, bias, *args)
    return _scan(hidden, gx, reset, keep, kernel, bias, unroll, with_gates)


@functools.partial(jax.custom_vjp, nondiff_argnums=(6, 7))
def gru_scan(hidden, gx, reset, keep, kernel, bias, unroll=1, reset_span=None, steps=None):
    """`(hidden [B, G], gx [T, B, 3G], reset [T, B], keep [T, B], kernel [G, 3G], bias [3G])
    -> (hidden [B, G], outputs [T, B, G])`.

    `gx` is the input projection of every step (r, z, n blocks); the state is zeroed where
    `reset` before the step and kept unchanged where `keep` is false (the output is computed
    either way). Same equations as `torch.nn.GRU`. `reset_span`: a promise that no run of steps
    without a reset is longer (the first run, from step 0, included), so long sequences run in
    chunks (module docstring); a broken promise gives wrong numbers, so pass it only where the
    data guarantee it. `steps` (an int array): only the first `steps` steps run; later ones
    leave the state unchanged and output zeros.
    """
    return _forward_any(hidden, gx, reset, keep, kernel, bias, steps, unroll, reset_span, False)


def _forward(hidden, gx, reset, keep, kernel, bias, unroll, reset_span, steps):
    schedule = (steps, unroll, reset_span, True)
    last, (out, *saved) = _forward_any(hidden, gx, reset, keep, kernel, bias, *schedule)
    return (last, out), (saved, reset, keep, kernel, steps)


def _backward(unroll, reset_span, residuals, cotangents):
    saved, reset, keep, kernel, steps = residuals  # saved: hp, r, z, n, hn, each [T, B, G]
    ct_last, ct_out = cotangents
    length = _chunk_length(reset.shape[0], reset_span)
    inputs = (ct_last, saved, ct_out, reset, keep, kernel)
    if steps is not None:
        d_hidden, d_gh, d_n = _reverse_prefix(*inputs, steps)
    elif length is not None:
        d_hidden, d_gh, d_n = _reverse_chunked(*inputs, unroll, length, reset_span - 1)
    else:
        d_hidden, d_gh, d_n = _reverse_scan(*inputs, unroll)
    g = d_n.shape[-1]
    d_gx = jnp.concatenate([d_gh[..., : 2 * g], d_n], axis=-1)  # r, z blocks shared; [T, B, 3G]
    d_kernel = jnp.einsum("tbg,tbk->gk", saved[0], d_gh)
    d_bias = d_gh.sum(axis=(0, 1))
    return d_hidden, d_gx, None, None, d_kernel, d_bias, None


gru_scan.defvjp(_forward, _backward)
