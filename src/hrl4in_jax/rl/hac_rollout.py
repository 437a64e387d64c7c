"""HAC's two-level training rollout: per-env state machines in one scan over env steps.

Each env carries its current subgoal, whether it is being tested, the step count of its segment
and the attempt count of its top-level sequence. Every step both actors run for every env and
`jnp.where` keeps the top level's proposal only where a new segment starts. Level 0 appends one
row per step to its ring; a segment ends on a subgoal hit, on the end goal, at the episode's end
or after H0 steps, and then level 1 appends one row (its hindsight action: the subgoal if hit,
else the subgoal-space point reached) and both close what ended. A top-level sequence ends at
the episode's end, on the end goal, or after H1 attempts, and so does the episode (the env's
`restart`, a truncation: the official code's training episodes end there too).

Exploration (training): level 1 always explores; level 0 explores unless its subgoal is being
tested (drawn with probability λ at each proposal). Exploring: with probability ρ a uniform
random action in the box, else the actor's plus Gaussian noise, clipped to the box.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from hrl4in_jax.envs.core import Env, State
from hrl4in_jax.envs.goal_space import GoalSpace
from hrl4in_jax.rl import row_ring
from hrl4in_jax.rl.hac_items import HACRow
from hrl4in_jax.rl.hac_sgd import Level
from hrl4in_jax.rl.row_ring import RowRing

FAR = float(np.finfo(np.float32).max)  # the closest approach before an episode's first step


class HACSetup(NamedTuple):
    """The static pieces of HAC's rollout."""

    env: Env  # AutoReset-wrapped, unbatched
    space: GoalSpace
    low: Level
    high: Level
    low_horizon: int  # H0: the most steps per subgoal
    high_horizon: int  # H1: the most subgoals per top-level sequence
    action_box: tuple[np.ndarray, np.ndarray]  # level 0's action bounds [A]
    subgoal_box: tuple[np.ndarray, np.ndarray]  # level 1's action bounds [D]
    action_noise: float  # Gaussian std as a share of the half-range
    subgoal_noise: float
    random_prob: float  # ρ
    test_prob: float  # λ


@struct.dataclass
class HACCarry:
    """Everything the rollout carries from step to step (leaves `[N, ...]` but the rings' and
    the key)."""

    env_state: State
    subgoal: jax.Array  # [N, D] the current segment's subgoal
    testing: jax.Array  # [N] bool, it is being tested
    need_subgoal: jax.Array  # [N] bool, a segment starts at this step
    seg_state: jax.Array  # [N, S] the state where the segment began
    seg_origin: jax.Array  # [N, G] the goal-space point there
    seg_steps: jax.Array  # [N] int32 steps taken in the segment
    seg_start: jax.Array  # [N] int32 the segment's first row in the low ring
    seq_attempts: jax.Array  # [N] int32 rows in the current top-level sequence
    seq_start: jax.Array  # [N] int32 its first row in the high ring
    min_goal_distance: jax.Array  # [N] the episode's closest approach to the end goal so far
    low_ring: RowRing
    high_ring: RowRing
    key: jax.Array


def explore(key, policy_action, box, noise, random_prob, greedy) -> jax.Array:
    """`[N, A]` exploring actions around `policy_action`; the policy's own where `greedy [N]`."""
    low, high = (jnp.asarray(b) for b in box)
    random_key, noise_key, pick_key = jax.random.split(key, 3)
    shape = policy_action.shape
    random = jax.random.uniform(random_key, shape, minval=low, maxval=high)
    std = noise * (high - low) / 2
    noisy = jnp.clip(policy_action + std * jax.random.normal(noise_key, shape), low, high)
    use_random = jax.random.uniform(pick_key, shape[:1]) < random_prob
    action = jnp.where(use_random[:, None], random, noisy)
    return jnp.where(greedy[:, None], policy_action, action)


def _rows(setup: HACSetup, obs: dict[str, jax.Array]) -> tuple[HACRow, HACRow]:
    """An example low and high row, shaped as one env's (for the rings)."""
    space = setup.space
    s = space.state(obs)
    a = jnp.zeros(setup.action_box[0].shape, jnp.float32)
    sg = space.achieved_subgoal(obs)
    g = space.achieved_goal(obs)
    false = jnp.zeros((), bool)
    low = HACRow(s, a, a, s, sg, sg, sg, false, false)
    high = HACRow(s, sg, sg, s, g, g, g, false, false)
    return low, high


def init_carry(
    setup: HACSetup, env_state: State, key: jax.Array, low_capacity: int, high_capacity: int
) -> HACCarry:
    """The carry at the start of training: every env about to propose its first subgoal."""
    n = env_state.reward.shape[0]
    one = jax.tree.map(lambda x: x[0], env_state.obs)
    low_row, high_row = _rows(setup, one)
    space = setup.space
    zeros = jnp.zeros((n,), jnp.int32)
    return HACCarry(
        env_state=env_state,
        subgoal=jnp.zeros((n, space.subgoal_dim), jnp.float32),
        testing=jnp.zeros((n,), bool),
        need_subgoal=jnp.ones((n,), bool),
        seg_state=space.state(env_state.obs),
        seg_origin=space.achieved_goal(env_state.obs),
        seg_steps=zeros,
        seg_start=zeros,
        seq_attempts=zeros,
        seq_start=zeros,
        min_goal_distance=jnp.full((n,), FAR, jnp.float32),
        low_ring=row_ring.ring_init(low_row, n, low_capacity),
        high_ring=row_ring.ring_init(high_row, n, high_capacity),
        key=key,
    )


def hac_step(setup: HACSetup, params: tuple[Any, Any], c: HACCarry) -> tuple[HACCarry, dict]:
    """One env step of every env; returns the carry, and the env's metrics and HAC's records of
    this step (leaves `[N]`)."""
    space, low_params, high_params = setup.space, params[0], params[1]
    key, sg_key, test_key, act_key = jax.random.split(c.key, 4)
    obs = c.env_state.obs
    s, goal = space.state(obs), space.goal(obs)

    # level 1 proposes where a segment starts (always exploring in training)
    proposal = setup.high.actor.apply(high_params["actor"], s, goal)
    never = jnp.zeros_like(c.need_subgoal)
    proposal = explore(
        sg_key, proposal, setup.subgoal_box, setup.subgoal_noise, setup.random_prob, never
    )
    new = c.need_subgoal
    test = jax.random.uniform(test_key, new.shape) < setup.test_prob
    subgoal = jnp.where(new[:, None], proposal, c.subgoal)
    testing = jnp.where(new, test, c.testing)
    seg_state = jnp.where(new[:, None], s, c.seg_state)
    seg_origin = jnp.where(new[:, None], space.achieved_goal(obs), c.seg_origin)
    seg_steps = jnp.where(new, 0, c.seg_steps)
    seg_start = jnp.where(new, c.low_ring.count, c.seg_start)
    seq_start = jnp.where(new & (c.seq_attempts == 0), c.high_ring.count, c.seq_start)

    # level 0 acts (greedily while its subgoal is tested)
    action = setup.low.actor.apply(low_params["actor"], s, subgoal)
    action = explore(
        act_key, action, setup.action_box, setup.action_noise, setup.random_prob, testing
    )
    nxt = jax.vmap(setup.env.step)(c.env_state, action)
    final = nxt.info["final_obs"]  # s' before any reset
    s_next = space.state(final)
    at_subgoal = space.achieved_subgoal(final)
    at_goal = space.achieved_goal(final)
    goal_now = space.goal(final)
    hit_low = setup.low.reached(subgoal, at_subgoal)
    hit_high = setup.high.reached(goal_now, at_goal)
    done = nxt.done
    floor = nxt.terminated & ~hit_high  # the episode ended without the goal (tip-over)

    no = jnp.zeros_like(done)
    low_row = HACRow(
        s, action, action, s_next, at_subgoal, subgoal, space.achieved_subgoal(obs), no, floor
    )
    low_ring = row_ring.append(c.low_ring, low_row, jnp.ones_like(done), seg_start)
    seg_steps = seg_steps + 1
    seg_end = hit_low | hit_high | done | (seg_steps >= setup.low_horizon)
    low_ring = row_ring.close(low_ring, seg_end, seg_start, seg_steps, setup.low_horizon)

    # level 1's row for the segment that ended
    hindsight = jnp.where(hit_low[:, None], subgoal, at_subgoal)
    maxed_out = (seg_steps >= setup.low_horizon) & ~hit_low & ~hit_high
    penalty = testing & maxed_out
    high_row = HACRow(
        seg_state, hindsight, subgoal, s_next, at_goal, goal_now, seg_origin, penalty, floor
    )
    high_ring = row_ring.append(c.high_ring, high_row, seg_end, seq_start)
    attempts = c.seq_attempts + seg_end.astype(jnp.int32)
    seq_end = seg_end & (done | hit_high | (attempts >= setup.high_horizon))
    high_ring = row_ring.close(high_ring, seq_end, seq_start, attempts, setup.high_horizon)
    # the attempt cap (or an end goal the env does not terminate on) ends the episode too
    nxt = jax.vmap(setup.env.restart)(nxt, seq_end)
    done = nxt.done

    distance = jnp.minimum(c.min_goal_distance, jnp.linalg.norm(at_goal - goal_now, axis=-1))
    record = {
        "segment_end": seg_end,
        "subgoal_hit": seg_end & hit_low,
        "tested": seg_end & testing,
        "penalty": seg_end & penalty,
        "sequence_end": seq_end,
        "goal_hit": seg_end & hit_high,
        "min_goal_distance": distance,
    }
    carry = HACCarry(
        env_state=nxt,
        subgoal=subgoal,
        testing=testing,
        need_subgoal=seg_end,
        seg_state=seg_state,
        seg_origin=seg_origin,
        seg_steps=seg_steps,
        seg_start=seg_start,
        seq_attempts=jnp.where(seq_end, 0, attempts),
        seq_start=seq_start,
        min_goal_distance=jnp.where(done, FAR, distance),
        low_ring=low_ring,
        high_ring=high_ring,
        key=key,
    )
    return carry, (nxt.metrics, record)


def collect(
    setup: HACSetup, params: tuple[Any, Any], carry: HACCarry, num_steps: int
) -> tuple[HACCarry, dict]:
    """`num_steps` steps of every env (the env's `refresh` first); the env's metrics and HAC's
    records come back with leaves `[T, N]`."""
    carry = carry.replace(env_state=jax.vmap(setup.env.refresh)(carry.env_state))
    return jax.lax.scan(lambda c, _: hac_step(setup, params, c), carry, None, length=num_steps)
