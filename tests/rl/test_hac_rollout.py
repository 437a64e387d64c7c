"""HAC's rollout state machine, replayed from what it stored: segments, hindsight actions,
penalties and sequences checked row by row in numpy on the point env."""

import jax
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig, HACConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.learners import hac
from hrl4in_jax.rl.hac_rollout import collect

H0, H1, STEPS, ENVS = 3, 2, 40, 3
CONFIG = TrainConfig(
    algo="hac",
    env=EnvConfig(name="point", point=PointConfig(max_steps=7, speed=0.2)),
    hac=HACConfig(
        horizon=H0,
        high_horizon=H1,
        subgoal_threshold=(0.15, 0.15),
        subgoal_test_prob=0.5,
        hidden=(8,),
        batch_size=8,
        buffer_episodes=400,  # the rings hold every row of the rollout
    ),
    ppo=PPOConfig(num_minibatches=1),
    num_envs=ENVS,
    num_steps=STEPS,
    total_env_steps=ENVS * STEPS,
)


@pytest.fixture(scope="module")
def rollout():
    from hrl4in_jax.learners.hac import make_setup

    learner, setup = hac.learner(CONFIG), make_setup(CONFIG)
    ts = learner.init(jax.random.key(0))
    carry, (env_metrics, records) = jax.jit(lambda c: collect(setup, ts.params, c, STEPS))(ts.carry)
    return jax.device_get((carry, env_metrics, records))


def _rows(ring, e):
    n = int(ring.count[e])
    assert n <= ring.seq_len.shape[1]
    pick = lambda x: np.asarray(x[e, :n])
    return jax.tree.map(pick, ring.rows), pick(ring.seq_start), pick(ring.seq_len)


def _segments(seq_start):
    """Index ranges of consecutive rows with the same sequence start."""
    bounds = np.flatnonzero(np.diff(seq_start)) + 1
    return np.split(np.arange(len(seq_start)), bounds)


def _hit(achieved, goal):
    return bool(np.all(np.abs(achieved - goal) <= 0.15))


def test_low_segments_end_as_the_rules_say(rollout):
    carry, _, records = rollout
    for e in range(ENVS):
        low, start, length = _rows(carry.low_ring, e)
        segments = _segments(start)
        closed = [s for s in segments if length[s[0]] > 0]
        assert int(records["segment_end"][:, e].sum()) == len(closed)
        assert len(segments) - len(closed) <= 1  # at most the running one is open
        for seg in segments:
            assert start[seg[0]] == seg[0] and len(seg) <= H0
            assert np.all(low.goal[seg] == low.goal[seg[0]])  # one subgoal per segment
            for k in seg[:-1]:  # inside a segment: no hit and no reset
                assert not _hit(low.achieved[k], low.goal[k])
                np.testing.assert_array_equal(low.next_state[k], low.state[k + 1])
        for seg in closed:
            assert np.all(length[seg] == len(seg))
            last = seg[-1]
            ended_episode = last + 1 < len(start) and not np.array_equal(
                low.next_state[last], low.state[last + 1]
            )
            hit = _hit(low.achieved[last], low.goal[last])
            assert hit or len(seg) == H0 or ended_episode
        np.testing.assert_array_equal(low.achieved, low.next_state)  # the point's position


def test_high_rows_hold_each_segments_hindsight_action_and_penalty(rollout):
    carry, _, records = rollout
    penalties = hits = 0
    for e in range(ENVS):
        low, start, length = _rows(carry.low_ring, e)
        high, high_start, high_length = _rows(carry.high_ring, e)
        closed = [s for s in _segments(start) if length[s[0]] > 0]
        assert len(high.state) == len(closed)
        for i, seg in enumerate(closed):
            first, last = seg[0], seg[-1]
            subgoal = low.goal[first]
            hit = _hit(low.achieved[last], subgoal)
            np.testing.assert_array_equal(high.state[i], low.state[first])
            np.testing.assert_array_equal(high.proposed[i], subgoal)
            np.testing.assert_array_equal(high.action[i], subgoal if hit else low.achieved[last])
            np.testing.assert_array_equal(high.next_state[i], low.next_state[last])
            np.testing.assert_array_equal(high.origin[i], low.state[first])
            if high.penalty[i]:
                assert len(seg) == H0 and not hit
            penalties += int(high.penalty[i])
            hits += int(hit)
        for seq in _segments(high_start):
            assert high_start[seq[0]] == seq[0] and len(seq) <= H1
            assert np.all(high.goal[seq] == high.goal[seq[0]])  # one end goal per sequence
            if high_length[seq[0]] > 0:
                assert np.all(high_length[seq] == len(seq))
        assert int(records["sequence_end"][:, e].sum()) == int(
            np.sum([high_length[s[0]] > 0 for s in _segments(high_start)])
        )
    assert penalties > 0 and hits > 0  # the rules above were exercised
    assert int(records["penalty"].sum()) == penalties


def test_every_top_level_sequence_end_ends_the_episode(rollout):
    # H1 = 2 attempts of at most 3 steps: the cap ends episodes before the env's 7-step limit
    _, env_metrics, records = rollout
    np.testing.assert_array_equal(records["sequence_end"], env_metrics["episode_done"])
    lengths = env_metrics["episode_length"][env_metrics["episode_done"]]
    assert np.any(lengths < 7) and np.all(lengths <= H0 * H1)


class CliffPointEnv:
    """The point env whose episode also terminates, without success, right of x = 0.3 (a
    stand-in for the door's tip-over); its metric `fell` says where."""

    def __new__(cls):
        from hrl4in_jax.envs.point import PointEnv

        class Cliff(PointEnv):
            def reset(self, key):
                out = super().reset(key)
                return out.replace(metrics=dict(out.metrics, fell=out.terminated))

            def step(self, state, action):
                out = super().step(state, action)
                fell = (out.obs["position"][0] > 0.3) & ~out.terminated
                return out.replace(
                    terminated=out.terminated | fell,
                    truncated=out.truncated & ~fell,
                    metrics=dict(out.metrics, fell=fell),
                )

        return Cliff(max_steps=7, speed=0.2)


def test_an_episode_ended_without_the_goal_floors_its_last_rows_at_both_levels():
    from hrl4in_jax.envs import AutoReset, EpisodeStats
    from hrl4in_jax.learners.hac import make_setup, ring_capacities
    from hrl4in_jax.rl.hac_rollout import init_carry

    setup = make_setup(CONFIG)._replace(env=EpisodeStats(AutoReset(CliffPointEnv())))
    ts = hac.learner(CONFIG).init(jax.random.key(1))
    env_state = jax.vmap(setup.env.reset)(jax.random.split(jax.random.key(2), ENVS))
    start = init_carry(setup, env_state, jax.random.key(3), *ring_capacities(CONFIG))
    carry, (env_metrics, _) = jax.jit(lambda c: collect(setup, ts.params, c, STEPS))(start)
    fell = np.asarray(env_metrics["fell"])  # [T, N]
    low = np.asarray(carry.low_ring.rows.floor[:, :STEPS]).T  # one low row per step
    np.testing.assert_array_equal(low, fell)
    assert fell.sum() > 0
    for e in range(ENVS):
        high, _, _ = _rows(carry.high_ring, e)
        assert high.floor.sum() == fell[:, e].sum()  # each fall ends one segment, floored
