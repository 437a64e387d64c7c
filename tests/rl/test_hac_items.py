"""HAC's items relabelled at sample time ≡ the official code's materialised items (numpy)."""

from collections import defaultdict

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.rl import row_ring
from hrl4in_jax.rl.hac_items import (
    ACTION,
    HINDSIGHT_GOAL,
    PENALTY,
    HACRow,
    box_reached,
    items_at,
    num_items,
    sample_items,
)

H, THRESHOLD, HER_GOALS = 5.0, 0.1, 2
# Two hand-built sequences of one env: three attempts (the first a missed tested subgoal, the
# last a hit of the level's goal), then one attempt that ended the episode (floored).
SEQUENCES = [
    [  # state, action, proposed, achieved, goal, penalty, floor
        (0.0, 0.3, 0.9, 0.0, 1.02, True, False),
        (1.0, 0.4, 0.4, 0.5, 1.02, False, False),
        (2.0, 0.5, 0.5, 1.0, 1.02, False, False),
    ],
    [(3.0, -0.2, -0.2, -0.7, 0.6, False, True)],
]


def official_items(sequences, her_goals, horizon, threshold):
    """The items the official code stores for each closed sequence, as expected counts: the
    hindsight action item and any penalty item of every row, and for each of the n = min(her, L)
    goals (the final state's, then n-1 uniform with replacement) one item per row."""
    out = defaultdict(float)
    reached = lambda g, x: abs(x - g) <= threshold
    for rows in sequences:
        length = len(rows)
        n = min(her_goals, length)
        for s, a, proposed, ach, goal, penalty, floor in rows:
            hit = reached(goal, ach)
            out[(s, ACTION, a, goal, 0.0 if hit else -1.0, hit, floor and not hit)] += 1
            if penalty:
                out[(s, PENALTY, proposed, goal, -horizon, True, True)] += 1
        for j in range(length):
            count = (n - 1) / length + (j == length - 1)
            g = rows[j][3]
            for s, a, _, ach, _, _, floor in rows:
                hit = reached(g, ach)
                key = (s, HINDSIGHT_GOAL, a, g, 0.0 if hit else -1.0, hit, floor and not hit)
                out[key] += count
    return dict(out)


def build_ring():
    ring = row_ring.ring_init(
        HACRow(*(jnp.zeros((1,)),) * 7, jnp.zeros((), bool), jnp.zeros((), bool)), 1, 8
    )
    start = 0
    for rows in SEQUENCES:
        for s, a, proposed, ach, goal, penalty, floor in rows:
            f = lambda v: jnp.full((1, 1), v, jnp.float32)
            b = lambda v: jnp.full((1,), v, bool)
            row = HACRow(
                f(s), f(a), f(proposed), f(s + 1), f(ach), f(goal), f(s), b(penalty), b(floor)
            )
            ring = row_ring.append(ring, row, b(True), jnp.full((1,), start, jnp.int32))
        length = jnp.full((1,), len(rows), jnp.int32)
        ring = row_ring.close(ring, jnp.ones((1,), bool), jnp.full((1,), start), length, 3)
        start += len(rows)
    return ring


def as_keys(items, weights):
    out = defaultdict(float)
    for i, w in enumerate(weights):
        key = (
            float(items.state[i, 0]),
            int(items.kind[i]),
            round(float(items.action[i, 0]), 6),
            round(float(items.goal[i, 0]), 6),
            float(items.reward[i]),
            bool(items.finished[i]),
            bool(items.floor[i]),
        )
        out[key] += w
    return dict(out)


def test_every_item_and_its_weight_match_the_official_materialisation():
    ring = build_ring()
    counts = np.asarray(num_items(ring, HER_GOALS))[0]
    assert counts.tolist() == [4, 3, 3, 2, 0, 0, 0, 0]  # 1 + min(2, L) (+1 for the penalty)
    envs, slots, choices, goal_rows, weights = [], [], [], [], []
    for slot, length in enumerate([3, 3, 3, 1]):
        for choice in range(counts[slot]):
            for j in range(length):  # each of a row's items is drawn with probability 1 / count
                envs.append(0), slots.append(slot), choices.append(choice), goal_rows.append(j)
                weights.append(1.0 / length)
    items = items_at(
        ring,
        *(jnp.asarray(x, jnp.int32) for x in (envs, slots, choices, goal_rows)),
        HER_GOALS,
        box_reached(jnp.array([THRESHOLD])),
        H,
    )
    ours = as_keys(items, weights)
    want = {
        (k[0], k[1], round(k[2], 6), round(k[3], 6), *k[4:]): v
        for k, v in official_items(SEQUENCES, HER_GOALS, H, THRESHOLD).items()
    }
    assert ours.keys() == want.keys()
    for key in want:
        assert ours[key] == pytest.approx(want[key]), key


def test_sampled_kinds_follow_the_item_counts():
    ring = build_ring()
    cumulative = row_ring.cumulative_weights(num_items(ring, HER_GOALS))
    reached = box_reached(jnp.array([THRESHOLD]))
    items, any_items = sample_items(
        jax.random.key(0), ring, cumulative, 60_000, HER_GOALS, reached, H
    )
    assert bool(any_items)
    kinds = np.bincount(np.asarray(items.kind), minlength=3) / 60_000
    np.testing.assert_allclose(kinds, np.array([4, 7, 1]) / 12, atol=0.01)
    assert set(np.asarray(items.state[:, 0]).tolist()) == {0.0, 1.0, 2.0, 3.0}
    # the hindsight goals of the first sequence are its achieved points, the final one most often
    first = np.asarray((items.kind == HINDSIGHT_GOAL) & (items.state[:, 0] < 3))
    goals = np.round(np.asarray(items.goal[first, 0]), 6)
    share = {g: np.mean(goals == g) for g in (0.0, 0.5, 1.0)}
    np.testing.assert_allclose(
        [share[0.0], share[0.5], share[1.0]], [1 / 6, 1 / 6, 4 / 6], atol=0.02
    )
    # distances of goals from where the sequence began (its first row's origin, state 0 / 3)
    origin = np.where(np.asarray(items.state[:, 0]) < 3, 0.0, 3.0)
    np.testing.assert_allclose(items.goal_from_start, np.abs(items.goal[:, 0] - origin), atol=1e-6)


def test_box_goal_test_is_inclusive_per_dimension():
    reached = box_reached(jnp.array([0.1, 0.2]))
    goal = jnp.zeros((4, 2))
    achieved = jnp.array([[0.1, 0.2], [0.1, 0.21], [-0.1, -0.2], [0.0, 0.0]])
    assert reached(goal, achieved).tolist() == [True, False, True, True]
