"""HAC (Hierarchical Actor-Critic, Levy et al.) with two levels, in one compiled update.

One update = the two-level rollout scan (`rl.hac_rollout`: exploration, subgoal tests, rows into
one ring per level) → `round(grad_steps_per_1k_steps · N · T / 1000)` gradient steps of both
levels on items relabelled at sample time (`rl.hac_items`: hindsight action, hindsight goal and
penalty items) with bounded critics (`rl.hac_sgd`). The env's goal space (`envs.goal_space`)
gives the goal-free state, the goals and the tests. The whole train state, rings included, is
one pytree, so the run layer vmaps it over seeds like the other learners.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.goal_space import GoalSpace
from hrl4in_jax.learners.api import EvalPolicy, Learner, Metrics, env_batched_fields
from hrl4in_jax.learners.env_factory import make_env, reset_envs
from hrl4in_jax.learners.metrics import all_finite, episode_metrics
from hrl4in_jax.learners.registry import LearnerEntry
from hrl4in_jax.nn.goal_mlp import BoundedCritic, GoalActor
from hrl4in_jax.rl import row_ring
from hrl4in_jax.rl.hac_items import box_reached, num_items
from hrl4in_jax.rl.hac_rollout import HACCarry, HACSetup, collect, init_carry
from hrl4in_jax.rl.hac_sgd import Level, gradient_steps, init_params
from hrl4in_jax.rl.ppo_update import make_optimizer


@struct.dataclass
class HACTrainState:
    """Everything one seed's HAC run needs to continue exactly (a checkpointable pytree)."""

    params: tuple[Any, Any]  # (level 0, level 1), each {"actor", "critic"}
    opt_states: tuple[Any, Any]
    carry: HACCarry
    update: jax.Array  # int32, updates done so far


def goal_space_of(env, name: str) -> GoalSpace:
    space = getattr(env.unwrapped, "goal_space", None)
    if space is None:
        raise ValueError(f"algo: env {name!r} has no goal space for hac")
    return space


def _box(low, high, shape) -> tuple[np.ndarray, np.ndarray]:
    low = np.broadcast_to(np.asarray(low, np.float32), shape).copy()
    return low, np.broadcast_to(np.asarray(high, np.float32), shape).copy()


def make_setup(config: TrainConfig) -> HACSetup:
    """The static pieces of HAC for `config`: env, goal space, both levels' networks."""
    hac = config.hac
    env = make_env(config.env)
    space = goal_space_of(env, config.env.name)
    threshold = hac.subgoal_threshold or space.subgoal_threshold
    if len(threshold) != space.subgoal_dim:
        raise ValueError(
            f"hac.subgoal_threshold: expected {space.subgoal_dim} values for env "
            f"{config.env.name!r}, got {len(threshold)}"
        )
    spec = env.action_spec
    action_box = _box(spec.low, spec.high, spec.shape)
    subgoal_box = space.subgoal_bounds()
    hidden = tuple(hac.hidden)

    def level(box, horizon, reached) -> Level:
        low, high = box
        mid, half = ((low + high) / 2).tolist(), ((high - low) / 2).tolist()
        return Level(
            actor=GoalActor(tuple(mid), tuple(half), hidden),
            critic=BoundedCritic(float(horizon), hidden),
            reached=reached,
            horizon=float(horizon),
            gamma=hac.gamma,
            actor_lr=hac.actor_lr,
            critic_lr=hac.critic_lr,
            her_goals=hac.her_goals,
        )

    return HACSetup(
        env=env,
        space=space,
        low=level(action_box, hac.horizon, box_reached(jnp.asarray(threshold, jnp.float32))),
        high=level(subgoal_box, hac.top_horizon, space.goal_reached),
        low_horizon=hac.horizon,
        high_horizon=hac.top_horizon,
        action_box=action_box,
        subgoal_box=subgoal_box,
        action_noise=hac.action_noise,
        subgoal_noise=hac.subgoal_noise,
        random_prob=hac.random_action_prob,
        test_prob=hac.subgoal_test_prob,
    )


def ring_capacities(config: TrainConfig) -> tuple[int, int]:
    """Rows per env of the level-0 and level-1 rings (see `HACConfig.buffer_episodes`)."""
    hac, n = config.hac, config.num_envs
    episode = min(config.env.max_steps, hac.horizon * hac.top_horizon)
    low = max(math.ceil(hac.buffer_episodes * episode / n), 2 * hac.horizon)
    high = max(math.ceil(hac.buffer_episodes * hac.top_horizon / n), 2 * hac.top_horizon)
    return low, high


def grad_steps_per_update(config: TrainConfig) -> int:
    return max(1, round(config.hac.grad_steps_per_1k_steps * config.steps_per_update / 1000))


def learner(config: TrainConfig) -> Learner:
    """The HAC learner for `config` (validated first; raises ValueError on bad fields)."""
    config.validate()
    hac = config.hac
    setup = make_setup(config)
    optimizer = make_optimizer(math.inf if hac.max_grad_norm is None else hac.max_grad_norm)
    num_envs, num_steps = config.num_envs, config.num_steps
    low_capacity, high_capacity = ring_capacities(config)
    levels = (setup.low, setup.high)
    num_grad_steps = grad_steps_per_update(config)

    def init(key: jax.Array) -> HACTrainState:
        key, env_key, low_key, high_key = jax.random.split(key, 4)
        env_state = reset_envs(setup.env, config.env, env_key, num_envs)
        obs = jax.tree.map(lambda x: x[0], env_state.obs)
        space = setup.space
        s, goal, subgoal = space.state(obs), space.goal(obs), space.achieved_subgoal(obs)
        params = (
            init_params(setup.low, low_key, s, subgoal),
            init_params(setup.high, high_key, s, goal),
        )
        opt_states = tuple({k: optimizer.init(v) for k, v in p.items()} for p in params)
        carry = init_carry(setup, env_state, key, low_capacity, high_capacity)
        return HACTrainState(params, opt_states, carry, jnp.int32(0))

    def update(ts: HACTrainState) -> tuple[HACTrainState, Metrics]:
        key, sgd_key = jax.random.split(ts.carry.key)
        carry, (env_metrics, records) = collect(
            setup, ts.params, ts.carry.replace(key=key), num_steps
        )
        rings = (carry.low_ring, carry.high_ring)
        cumulative = tuple(row_ring.cumulative_weights(num_items(r, hac.her_goals)) for r in rings)
        collected = (ts.update + 1) * config.steps_per_update
        active = collected >= hac.learning_starts
        params, opt_states, sgd = gradient_steps(
            sgd_key,
            levels,
            optimizer,
            ts.params,
            ts.opt_states,
            rings,
            cumulative,
            batch=hac.batch_size,
            num_steps=num_grad_steps,
            active=active,
        )
        new_ts = HACTrainState(params, opt_states, carry, ts.update + 1)
        metrics = _metrics(new_ts, env_metrics, records, sgd, config.steps_per_update)
        metrics["learning"] = active.astype(jnp.int32)
        return new_ts, metrics

    return Learner(init=init, update=update, env_batched=_env_batched)


def _env_batched(ts: HACTrainState) -> HACTrainState:
    """The carry's per-env leaves, the rings included (one ring per env), but its key."""
    fields = {f: True for f in HACCarry.__dataclass_fields__}
    carry = HACCarry(**{**fields, "key": False})
    return env_batched_fields(ts, HACTrainState(False, False, carry, False))


def _metrics(
    ts: HACTrainState,
    env_metrics: dict[str, jax.Array],
    records: dict[str, jax.Array],
    sgd: tuple[dict[str, jax.Array], dict[str, jax.Array]],
    steps_per_update: int,
) -> Metrics:
    """The flat dict of scalars the run layer logs for one HAC update (spec section 11's
    diagnostics among them)."""
    total = lambda name: jnp.sum(records[name].astype(jnp.float32))
    ratio = lambda a, b: total(a) / jnp.maximum(total(b), 1.0)
    done = env_metrics["episode_done"].astype(jnp.float32)
    closest = jnp.sum(records["min_goal_distance"] * done) / jnp.maximum(jnp.sum(done), 1.0)
    metrics = {
        **episode_metrics(env_metrics),
        "episode_min_goal_distance": jnp.where(jnp.sum(done) > 0, closest, jnp.nan),
        "low/subgoal_hit_rate": ratio("subgoal_hit", "segment_end"),
        "low/segment_length": records["segment_end"].size / jnp.maximum(total("segment_end"), 1),
        "high/goal_hit_rate": ratio("goal_hit", "segment_end"),
        "high/test_rate": ratio("tested", "segment_end"),
        "high/penalty_rate": ratio("penalty", "segment_end"),
        "high/penalty_per_test": ratio("penalty", "tested"),
        "high/sequences": total("sequence_end"),
        "env_steps": ts.update * steps_per_update,
        "update": ts.update,
    }
    rings = (ts.carry.low_ring, ts.carry.high_ring)
    for prefix, level_sgd, ring in zip(("low/", "high/"), sgd, rings, strict=True):
        metrics.update({prefix + k: v for k, v in level_sgd.items()})
        metrics[prefix + "buffer_rows"] = jnp.sum(row_ring.live(ring).astype(jnp.float32))
    finite = all_finite((sgd, ts.params))
    metrics["nonfinite"] = jnp.logical_not(finite).astype(jnp.int32)
    return metrics


def eval_policy(config: TrainConfig, greedy: bool, full_body: int) -> EvalPolicy:
    """HAC's test-time policy: both levels greedy, no subgoal tests, the top level not capped
    (it proposes until the episode ends). The actors are deterministic, so `greedy` changes
    nothing. `params` is `(level 0 actor, level 1 actor)`."""
    setup = make_setup(config)
    space = setup.space

    def init(params, first):
        n = first.reward.shape[0]
        zeros = jnp.zeros((n,), jnp.int32)
        return jnp.zeros((n, space.subgoal_dim), jnp.float32), zeros, jnp.ones((n,), bool)

    def act_fn(params, carry, state, key):
        subgoal, steps, need = carry
        s, goal = space.state(state.obs), space.goal(state.obs)
        proposal = setup.high.actor.apply(params[1], s, goal)
        subgoal = jnp.where(need[:, None], proposal, subgoal)
        steps = jnp.where(need, 0, steps)
        action = setup.low.actor.apply(params[0], s, subgoal)
        info = {
            "selector": jnp.full(need.shape, full_body, jnp.int32),
            "subgoal": subgoal,
            "decision": need,
        }
        return (subgoal, steps, need), action, info

    def observe(params, carry, state):
        subgoal, steps, _ = carry
        steps = steps + 1
        reached = setup.low.reached(subgoal, space.achieved_subgoal(state.obs))
        goal_hit = setup.high.reached(space.goal(state.obs), space.achieved_goal(state.obs))
        ended = reached | goal_hit | state.done | (steps >= setup.low_horizon)
        return (subgoal, steps, ended), {"option_end": ended, "reached": reached}

    return EvalPolicy(init=init, act=act_fn, observe=observe)


ENTRY = LearnerEntry(
    learner=learner,
    eval_policy=eval_policy,
    policy_params=lambda ts: (ts.params[0]["actor"], ts.params[1]["actor"]),
)
