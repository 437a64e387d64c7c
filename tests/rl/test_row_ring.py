"""Per-env row rings: masked appends, published sequence lengths, FIFO eviction, sampling."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.rl import row_ring


def _ring(capacity=5):
    return row_ring.ring_init({"x": jnp.zeros((2,))}, num_envs=2, capacity=capacity)


def _append(ring, values, mask, start):
    rows = {"x": jnp.asarray(values, jnp.float32)[:, None] * jnp.ones((2, 2))}
    return row_ring.append(ring, rows, jnp.asarray(mask), jnp.asarray(start, jnp.int32))


def test_masked_appends_advance_each_env_on_its_own():
    ring = _ring()
    ring = _append(ring, [1, 10], [True, False], [0, 0])
    ring = _append(ring, [2, 20], [True, True], [0, 0])
    assert ring.count.tolist() == [2, 1]
    np.testing.assert_array_equal(ring.rows["x"][0, :3, 0], [1, 2, 0])
    np.testing.assert_array_equal(ring.rows["x"][1, :2, 0], [20, 0])
    assert not row_ring.live(ring).any()  # nothing closed yet


def test_closing_publishes_the_length_of_every_row_of_the_sequence():
    ring = _ring()
    for v in (1, 2, 3):
        ring = _append(ring, [v, v], [True, True], [0, 0])
    ring = row_ring.close(ring, jnp.array([True, False]), jnp.array([0, 0]), jnp.array([3, 3]), 4)
    assert ring.seq_len[0].tolist() == [3, 3, 3, 0, 0] and not ring.seq_len[1].any()
    assert row_ring.live(ring)[0].tolist() == [True, True, True, False, False]


def test_a_sequence_whose_first_row_was_overwritten_is_not_live():
    ring = _ring(capacity=4)
    for start, length in ((0, 3), (3, 3)):  # rows 0-2, then 3-5 (rows 4, 5 overwrite 0, 1)
        for _ in range(length):
            ring = _append(ring, [start, start], [True, True], [start, start])
        ring = row_ring.close(ring, jnp.array([True, True]), jnp.full(2, start), jnp.full(2, 3), 3)
    live = np.asarray(row_ring.live(ring))[0]
    slot_of_row = {r: r % 4 for r in range(6)}
    assert live[slot_of_row[3]] and live[slot_of_row[4]] and live[slot_of_row[5]]
    assert not live[slot_of_row[2]]  # row 2's sequence began at row 0, now gone
    idx = row_ring.absolute_index(ring, jnp.zeros(4, jnp.int32), jnp.arange(4))
    assert idx.tolist() == [4, 5, 2, 3]


def test_draws_cover_every_weighted_row_in_proportion_and_nothing_else():
    weights = jnp.array([[0, 1, 3, 0], [2, 0, 0, 2]], jnp.int32)
    cumulative = row_ring.cumulative_weights(weights)
    env, slot, any_rows = row_ring.draw(jax.random.key(0), cumulative, 4, 40_000)
    assert bool(any_rows)
    counts = np.zeros((2, 4))
    np.add.at(counts, (np.asarray(env), np.asarray(slot)), 1)
    assert np.all(counts[np.asarray(weights) == 0] == 0)
    np.testing.assert_allclose(counts / counts.sum(), np.asarray(weights) / 8, atol=0.01)


def test_an_empty_ring_draws_in_range_and_says_so():
    cumulative = row_ring.cumulative_weights(jnp.zeros((2, 3), jnp.int32))
    env, slot, any_rows = row_ring.draw(jax.random.key(1), cumulative, 3, 8)
    assert not bool(any_rows) and int(env.max()) < 2 and int(slot.max()) < 3
