"""Flat recurrent PPO: one update = rollout scan → GAE → epochs × minibatches, all on device.

`learner(config)` gives the run layer a `Learner(init, update)` of one seed; everything an
update needs to continue exactly lives in `PPOTrainState`. `run_jitted(config, key)` runs a
whole training of one seed as one jitted program (for tests and quick experiments).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.core import State
from hrl4in_jax.learners.api import (
    EvalPolicy,
    Learner,
    Metrics,
    agent_policy,
    env_batched_fields,
    run_updates,
    whole_body_info,
)
from hrl4in_jax.learners.env_factory import check_encoder, make_env, make_network, reset_envs
from hrl4in_jax.learners.metrics import all_finite, episode_metrics
from hrl4in_jax.learners.registry import LearnerEntry
from hrl4in_jax.rl.flat_agent import FlatMemory, flat_agent
from hrl4in_jax.rl.gae import gae
from hrl4in_jax.rl.learner_update import Sequences, ppo_learner_update, sgd_summary
from hrl4in_jax.rl.ppo_update import make_optimizer
from hrl4in_jax.rl.rollout import RolloutCarry, Transition, collect


@struct.dataclass
class PPOTrainState:
    """Everything one seed's run needs to continue exactly (a checkpointable pytree)."""

    params: Any
    opt_state: Any
    env_state: State  # batched over num_envs
    hidden: jax.Array  # [N, G] GRU state at the start of the next rollout
    episode_start: jax.Array  # [N] bool, the next observation starts an episode
    key: jax.Array  # raw uint32 PRNG key
    update: jax.Array  # int32, updates done so far


def learner(config: TrainConfig) -> Learner:
    """The flat PPO learner for `config` (validated first; raises ValueError on bad fields)."""
    config.validate()
    ppo = config.ppo
    env = make_env(config.env)
    check_encoder(env, config.network)
    model = make_network(env.action_spec, config.network)
    optimizer = make_optimizer(ppo.max_grad_norm)
    num_envs, num_steps, num_updates = config.num_envs, config.num_steps, config.num_updates
    bootstrap = not config.env.timeout_terminal
    agent = flat_agent(model, bootstrap_truncation=bootstrap)

    def init(key: jax.Array) -> PPOTrainState:
        key, env_key, param_key = jax.random.split(key, 3)
        env_state = reset_envs(env, config.env, env_key, num_envs)
        start = jnp.ones((num_envs,), bool)
        params = model.init(param_key, model.initial_hidden(num_envs), env_state.obs, start)
        memory = agent.init(params, env_state.obs)
        return PPOTrainState(
            params=params,
            opt_state=optimizer.init(params),
            env_state=env_state,
            hidden=memory.hidden,
            episode_start=memory.episode_start,
            key=key,
            update=jnp.int32(0),
        )

    def update(ts: PPOTrainState) -> tuple[PPOTrainState, Metrics]:
        key, rollout_key, sgd_key = jax.random.split(ts.key, 3)
        carry = RolloutCarry(ts.env_state, FlatMemory(ts.hidden, ts.episode_start), rollout_key)
        carry, traj = collect(env, agent, ts.params, carry, num_steps)
        memory, policy = carry.memory, traj.agent.policy
        _, _, last_value = model.apply(
            ts.params, memory.hidden, carry.env_state.obs, memory.episode_start
        )
        advantages, returns = gae(
            traj.reward,
            policy.value,
            traj.terminated,
            traj.truncated,
            traj.agent.final_value if bootstrap else None,
            last_value,
            gamma=ppo.gamma,
            lam=ppo.gae_lambda,
            timeout_terminal=not bootstrap,
        )
        seqs = Sequences(
            traj.obs,
            policy.reset,
            policy.action,
            policy.log_prob,
            policy.value,
            advantages,
            returns,
        )
        params, opt_state, sgd = ppo_learner_update(
            ppo,
            model,
            optimizer,
            ts.params,
            ts.opt_state,
            ts.hidden,
            seqs,
            key=sgd_key,
            update=ts.update,
            num_updates=num_updates,
        )
        new_ts = PPOTrainState(
            params=params,
            opt_state=opt_state,
            env_state=carry.env_state,
            hidden=memory.hidden,
            episode_start=memory.episode_start,
            key=key,
            update=ts.update + 1,
        )
        return new_ts, _update_metrics(new_ts, traj, sgd, num_envs * num_steps)

    return Learner(init=init, update=update, env_batched=_env_batched)


def _env_batched(ts: PPOTrainState) -> PPOTrainState:
    """The env states, recurrent states and episode-start flags carry the env batch."""
    fields = PPOTrainState(False, False, True, True, True, False, False)
    return env_batched_fields(ts, fields)


def _update_metrics(
    ts: PPOTrainState,
    traj: Transition,
    sgd: dict[str, jax.Array],
    steps_per_update: int,
) -> Metrics:
    """The flat dict of scalars the run layer logs for one update."""
    metrics = sgd_summary(sgd)
    finite = all_finite(sgd) & all_finite(ts.params)
    metrics.update(
        episode_metrics(traj.metrics),
        env_steps=ts.update * steps_per_update,
        update=ts.update,
        nonfinite=jnp.logical_not(finite).astype(jnp.int32),
    )
    return metrics


def run_jitted(config: TrainConfig, key: jax.Array) -> tuple[PPOTrainState, Metrics]:
    """The whole run of one seed as one jitted program; metrics leaves are `[num_updates]`."""
    flat = learner(config)

    @jax.jit
    def run(k):
        return run_updates(flat, flat.init(k), config.num_updates)

    return run(key)


def eval_policy(config: TrainConfig, greedy: bool, full_body: int) -> EvalPolicy:
    """The trained flat policy for the evaluator; its `params` are the network parameters."""
    model = make_network(make_env(config.env).action_spec, config.network)
    whole_body = lambda memory, acted: whole_body_info(acted.value.shape[0], full_body)
    return agent_policy(flat_agent(model, greedy), whole_body)


ENTRY = LearnerEntry(learner=learner, eval_policy=eval_policy, policy_params=lambda ts: ts.params)
