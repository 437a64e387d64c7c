"""Per-env FIFO rings of rows that belong to sequences, for replay relabelled at sample time.

Each env has its own ring of `C` rows (leaves `[N, C, ...]`) and writes at its own pace: a row is
appended where a mask is set (HAC's level 0 every step; level 1 only where a segment ends), so
the number of rows added per step is data-dependent. Each row records the absolute index of the
first row of its sequence (`seq_start`) and, once the sequence has closed, its length
(`seq_len`; 0 while open), so a sampler can reach every row of a sampled row's sequence (the
hindsight goals). A row is live while its sequence is closed and wholly in the ring; sampling
draws live rows with integer weights (each row's number of virtual items).

Why not flashbax: its buffers' `add` writes a fixed-size batch and moves the write index by the
whole batch, and its samplers draw uniformly (or by a sum tree's priorities) over what was
written; HAC appends a data-dependent set of rows per step and needs each row's sequence end,
known only later. Padding with invalid rows would waste capacity (by the mean segment length at
level 1) and bias uniform sampling; one flashbax buffer per env selected by a mask would copy the
buffer every step. The masked scatter here is the same O(N) work per step as a plain add.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class RowRing:
    rows: Any  # pytree, leaves [N, C, ...]
    seq_start: jax.Array  # [N, C] int32, absolute index (per env) of the sequence's first row
    seq_len: jax.Array  # [N, C] int32, the sequence's length once closed, else 0
    count: jax.Array  # [N] int32, rows written so far per env (the next row's absolute index)

    @property
    def capacity(self) -> int:
        return self.seq_len.shape[1]


def ring_init(row: Any, num_envs: int, capacity: int) -> RowRing:
    """Empty rings for rows shaped like `row` (one unbatched row's pytree)."""
    rows = jax.tree.map(lambda x: jnp.zeros((num_envs, capacity, *x.shape), x.dtype), row)
    zeros = jnp.zeros((num_envs, capacity), jnp.int32)
    return RowRing(rows, zeros, zeros, jnp.zeros((num_envs,), jnp.int32))


def _env_index(ring: RowRing) -> jax.Array:
    return jnp.arange(ring.count.shape[0])


def append(ring: RowRing, rows: Any, mask: jax.Array, seq_start: jax.Array) -> RowRing:
    """Writes `rows` (leaves `[N, ...]`) where `mask [N]`, each the next row of its env's ring,
    in the sequence that starts at absolute index `seq_start [N]`; the oldest rows go first."""
    c = ring.capacity
    slot = jnp.where(mask, ring.count % c, c)  # c: out of range, dropped
    env = _env_index(ring)
    put = lambda buf, x: buf.at[env, slot].set(x.astype(buf.dtype), mode="drop")
    return RowRing(
        rows=jax.tree.map(put, ring.rows, rows),
        seq_start=put(ring.seq_start, seq_start),
        seq_len=put(ring.seq_len, jnp.zeros_like(seq_start)),
        count=ring.count + mask.astype(jnp.int32),
    )


def close(
    ring: RowRing, mask: jax.Array, seq_start: jax.Array, length: jax.Array, max_len: int
) -> RowRing:
    """Publishes the length of the sequences that end where `mask [N]`: rows `seq_start [N]` …
    `seq_start + length - 1` (`length <= max_len`) become live."""
    c = ring.capacity
    offset = jnp.arange(max_len)[None, :]  # [1, M]
    inside = mask[:, None] & (offset < length[:, None])  # [N, M]
    slot = jnp.where(inside, (seq_start[:, None] + offset) % c, c)
    env = jnp.broadcast_to(_env_index(ring)[:, None], slot.shape)
    lengths = jnp.broadcast_to(length[:, None], slot.shape)
    return ring.replace(seq_len=ring.seq_len.at[env, slot].set(lengths, mode="drop"))


def live(ring: RowRing) -> jax.Array:
    """`[N, C]` bool: the row's sequence has closed and all of it is still in the ring."""
    return (ring.seq_len > 0) & (ring.count[:, None] - ring.seq_start <= ring.capacity)


def gather(ring: RowRing, env: jax.Array, index: jax.Array) -> Any:
    """The rows of envs `env [B]` at absolute indices `index [B]` (leaves `[B, ...]`)."""
    slot = index % ring.capacity
    return jax.tree.map(lambda x: x[env, slot], ring.rows)


def absolute_index(ring: RowRing, env: jax.Array, slot: jax.Array) -> jax.Array:
    """The absolute index of the row in `slot` of env `env`'s ring (the latest one written)."""
    count = ring.count[env]
    behind = (count - 1 - slot) % ring.capacity  # how many rows were written after it
    return count - 1 - behind


def cumulative_weights(weights: jax.Array) -> jax.Array:
    """The running sum `[N·C]` (int32) of the rows' integer weights `[N, C]`, for `draw`; compute
    it once while the ring does not change (e.g. before a scan of gradient steps)."""
    return jnp.cumsum(weights.reshape(-1).astype(jnp.int32))


def draw(
    key: jax.Array, cumulative: jax.Array, capacity: int, batch: int
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """`batch` rows drawn with replacement, each with probability ∝ its weight.

    Returns `(env [B], slot [B], any)`, `any` false when every weight is 0 (the draws are then
    meaningless but in range).
    """
    total = cumulative[-1]
    u = jax.random.randint(key, (batch,), 0, jnp.maximum(total, 1))
    flat = jnp.minimum(jnp.searchsorted(cumulative, u, side="right"), cumulative.shape[0] - 1)
    return flat // capacity, flat % capacity, total > 0
