"""HRL4IN: a high level that sets relative subgoals and an embodiment selector, a masked low
level rewarded intrinsically, both recurrent PPO learners, in one compiled update.

One update = the rollout scan of the two-level agent (`rl.hrl_agent`) → LL GAE (option ends
terminal) and HL GAE over the options that end in the rollout (one carried in from the last
rollout included, one still running deferred: the authors' asynchronous storage) → PPO epochs
for each level. Flat PPO's pieces (networks, loss, epochs, GAE) are reused.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.core import SubgoalSpace
from hrl4in_jax.learners.api import EvalPolicy, Learner, Metrics, agent_policy, env_batched_fields
from hrl4in_jax.learners.env_factory import (
    actor_critic,
    check_encoder,
    make_env,
    make_network,
    reset_envs,
)
from hrl4in_jax.learners.metrics import all_finite, episode_metrics
from hrl4in_jax.learners.registry import LearnerEntry
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead, ProductHead, with_std_scale
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.gae import gae
from hrl4in_jax.rl.hl_entries import hl_rows, trained_decisions
from hrl4in_jax.rl.hrl_agent import HRLAct, HRLMemory, HRLSetup, hrl_agent, ll_observation
from hrl4in_jax.rl.learner_update import Sequences, pack_counted, ppo_learner_update, sgd_summary
from hrl4in_jax.rl.option_gae import option_gae
from hrl4in_jax.rl.ppo_update import make_optimizer
from hrl4in_jax.rl.rollout import RolloutCarry, Transition, collect


@struct.dataclass
class HRLTrainState:
    """Everything one seed's HRL4IN run needs to continue exactly (a checkpointable pytree)."""

    hl_params: Any
    hl_opt_state: Any
    ll_params: Any
    ll_opt_state: Any
    carry: RolloutCarry  # env states, the agent's `HRLMemory`, key: what the next rollout continues
    update: jax.Array  # int32, updates done so far


def make_hl_network(space: SubgoalSpace, config: TrainConfig) -> ActorCritic:
    """The HL actor-critic: a bounded Gaussian relative subgoal (+ the selector categorical)."""
    hrl, net = config.hrl.with_defaults(space.defaults), config.network
    subgoal = GaussianHead(
        dim=space.dim,
        mid=0.0,
        half_range=space.half_range,
        init_std=tuple(hrl.subgoal_init_std),
        min_std=tuple(hrl.subgoal_min_std),
        scheduled=hrl.subgoal_std_scheduled,
    )
    heads = (subgoal, MultiDiscreteHead((space.num_selectors,))) if hrl.use_selector else (subgoal,)
    return actor_critic(ProductHead(heads), net)


def make_setup(config: TrainConfig) -> HRLSetup:
    """The static pieces of the two-level agent for `config`: env, subgoal space, networks."""
    env = make_env(config.env)
    check_encoder(env, config.network)
    space = getattr(env.unwrapped, "subgoal_space", None)
    if space is None:
        raise ValueError(f"algo: env {config.env.name!r} has no subgoal space for hrl4in")
    hrl = config.hrl.with_defaults(space.defaults)
    for name in ("subgoal_init_std", "subgoal_min_std"):
        if len(getattr(hrl, name)) != space.dim:
            raise ValueError(
                f"hrl.{name}: expected {space.dim} values for env {config.env.name!r}, "
                f"got {len(getattr(hrl, name))}"
            )
    if hrl.intrinsic == "original" and space.potential is None:
        raise ValueError(
            f"hrl.intrinsic: env {config.env.name!r} has no 'original' LL potential; use 'paper'"
        )
    return HRLSetup(
        env=env,
        space=space,
        hl_model=make_hl_network(space, config),
        # the LL resets at every option start, at most `option_len` steps apart
        ll_model=make_network(env.action_spec, config.network).clone(reset_span=hrl.option_len),
        use_selector=hrl.use_selector,
        option_len=hrl.option_len,
        intrinsic=hrl.intrinsic,
        intrinsic_scale=hrl.intrinsic_scale,
        bootstrap_truncation=not config.env.timeout_terminal,
    )


def learner(config: TrainConfig) -> Learner:
    """The HRL4IN learner for `config` (validated first; raises ValueError on bad fields)."""
    config.validate()
    hrl = config.hrl
    setup = make_setup(config)
    env, space = setup.env, setup.space
    ll_opt = make_optimizer(config.ppo.max_grad_norm)
    hl_opt = make_optimizer(hrl.hl.max_grad_norm)
    num_envs, num_steps, num_updates = config.num_envs, config.num_steps, config.num_updates
    agent = hrl_agent(setup)

    def init(key: jax.Array) -> HRLTrainState:
        key, env_key, hl_key, ll_key, sample_key = jax.random.split(key, 5)
        env_state = reset_envs(env, config.env, env_key, num_envs)
        hidden = setup.ll_model.initial_hidden(num_envs)
        start = jnp.ones((num_envs,), bool)
        options = opts.no_options(num_envs, space.dim)
        hl_params = setup.hl_model.init(hl_key, hidden, env_state.obs, start)
        ll_obs = ll_observation(env_state.obs, opts.ll_inputs(space, options, env_state.obs))
        ll_params = setup.ll_model.init(ll_key, hidden, ll_obs, start)
        memory = agent.init((hl_params, ll_params), env_state.obs)
        carry = RolloutCarry(env_state, memory, sample_key)
        return HRLTrainState(
            hl_params=hl_params,
            hl_opt_state=hl_opt.init(hl_params),
            ll_params=ll_params,
            ll_opt_state=ll_opt.init(ll_params),
            carry=carry,
            update=jnp.int32(0),
        )

    def subgoal_std_scale(update: jax.Array) -> jax.Array:
        """1 at the first update, `hrl.subgoal_std_final` at the last, linear in between."""
        progress = jnp.minimum(update.astype(jnp.float32) / max(num_updates - 1, 1), 1.0)
        return 1.0 + (hrl.subgoal_std_final - 1.0) * progress

    def update(ts: HRLTrainState) -> tuple[HRLTrainState, Metrics]:
        std_scale = subgoal_std_scale(ts.update)
        if hrl.subgoal_std_scheduled:
            ts = ts.replace(hl_params=with_std_scale(ts.hl_params, std_scale))
        key, hl_sgd_key, ll_sgd_key = jax.random.split(ts.carry.key, 3)
        start = ts.carry.replace(key=key)
        params = (ts.hl_params, ts.ll_params)
        carry, traj = collect(env, agent, params, start, num_steps)
        ll_params, ll_opt_state, ll_sgd = _update_ll(ts, start.memory, carry, traj, ll_sgd_key)
        hl_params, hl_opt_state, hl_sgd = _update_hl(ts, start.memory, carry, traj, hl_sgd_key)
        frozen = ts.update < hrl.hl_freeze_updates
        keep = lambda old, new: jax.tree.map(lambda o, n: jnp.where(frozen, o, n), old, new)
        new_ts = HRLTrainState(
            hl_params=keep(ts.hl_params, hl_params),
            hl_opt_state=keep(ts.hl_opt_state, hl_opt_state),
            ll_params=ll_params,
            ll_opt_state=ll_opt_state,
            carry=carry,
            update=ts.update + 1,
        )
        metrics = _metrics(space, new_ts, traj, ll_sgd, hl_sgd, num_envs * num_steps)
        metrics["hl_frozen"] = frozen.astype(jnp.int32)
        # the share of envs whose option ran across the rollout's start (trained now if it ended)
        metrics["hl/carried_options"] = jnp.mean(start.memory.options.need_decision == 0)
        metrics["hl/subgoal_std_scale"] = std_scale
        return new_ts, metrics

    def _update_ll(ts, start, carry, traj, key):
        """The LL's PPO update: GAE with option ends terminal, then its epochs (`start` the
        agent's memory at the rollout's start, `carry` the rollout's carry at its end)."""
        ppo, step, memory = config.ppo, traj.agent, carry.memory
        extra = opts.ll_inputs(space, memory.options, carry.env_state.obs)
        _, _, last_value = setup.ll_model.apply(
            ts.ll_params,
            memory.ll_hidden,
            ll_observation(carry.env_state.obs, extra),
            memory.options.need_decision,
        )
        advantages, returns = gae(
            step.ll_reward,
            step.ll.value,
            step.option_end,
            jnp.zeros_like(step.option_end),
            None,
            last_value,
            gamma=ppo.gamma,
            lam=ppo.gae_lambda,
            timeout_terminal=True,
        )
        seqs = Sequences(
            ll_observation(traj.obs, step.ll_extra),
            step.ll.reset,  # the LL starts afresh with every option
            step.ll.action,
            step.ll.log_prob,
            step.ll.value,
            advantages,
            returns,
        )
        return ppo_learner_update(
            ppo,
            setup.ll_model,
            ll_opt,
            ts.ll_params,
            ts.ll_opt_state,
            start.ll_hidden,
            seqs,
            key=key,
            update=ts.update,
            num_updates=num_updates,
        )

    def _update_hl(ts, start, carry, traj, key):
        """The HL's PPO update: GAE over the options that end in this rollout (the one carried
        in from the last rollout first), then epochs over their decisions."""
        ppo, step, memory = hrl.hl, traj.agent, carry.memory
        _, _, last_value = setup.hl_model.apply(
            ts.hl_params, memory.hl_hidden, carry.env_state.obs, memory.episode_start
        )
        carried = jnp.logical_not(start.options.need_decision)  # an option ran across the start
        rows = hl_rows(  # [T + 1, N]
            start.hl_record,
            carried,
            start.options.length,
            traj.obs,
            step.hl.reset,
            step.hl.action,
            step.hl.log_prob,
            step.hl.value,
            step.decision,
            traj.reward,
            traj.terminated,
            traj.truncated,
            step.hl_final_value,
        )
        trained = trained_decisions(rows.decision, jnp.logical_not(memory.options.need_decision))
        advantages, returns = option_gae(
            rows.decision,
            rows.reward,
            rows.terminated,
            rows.truncated,
            rows.value,
            rows.final_value,
            last_value,
            ppo.gamma,
            ppo.gae_lambda,
            steps=rows.steps,
            trained=trained,
            smdp=hrl.hl_return == "smdp",
            timeout_terminal=config.env.timeout_terminal,
        )
        seqs = Sequences(
            rows.obs,
            rows.reset,
            rows.action,
            rows.log_prob,
            rows.value,
            advantages,
            returns,
            mask=trained,
            keep=trained,
        )
        hidden0 = jnp.where(carried[:, None], start.hl_record.hidden, start.hl_hidden)
        return ppo_learner_update(
            ppo,
            setup.hl_model,
            hl_opt,
            ts.hl_params,
            ts.hl_opt_state,
            hidden0,
            pack_counted(seqs),  # its replays then run over the trained decisions only
            key=key,
            update=ts.update,
            num_updates=num_updates,
        )

    return Learner(init=init, update=update, env_batched=_env_batched)


def _env_batched(ts: HRLTrainState) -> HRLTrainState:
    """Everything in the rollout carry but its key carries the env batch."""
    carry = RolloutCarry(env_state=True, memory=True, key=False)
    return env_batched_fields(ts, HRLTrainState(False, False, False, False, carry, False))


def _metrics(
    space: SubgoalSpace,
    ts: HRLTrainState,
    traj: Transition,
    ll_sgd: dict[str, jax.Array],
    hl_sgd: dict[str, jax.Array],
    steps_per_update: int,
) -> Metrics:
    """The flat dict of scalars the run layer logs for one HRL4IN update."""
    step = traj.agent
    ended = step.option_end.astype(jnp.float32)  # [T, N]
    num_options = jnp.maximum(jnp.sum(ended), 1.0)
    energy = jnp.asarray(space.energy)[step.selector]
    max_energy = float(np.max(space.energy))
    metrics = {
        **episode_metrics(traj.metrics),
        **sgd_summary(ll_sgd),
        **sgd_summary(hl_sgd, "hl/"),
        "energy_saving": 1.0 - jnp.mean(energy) / max_energy,
        "option_length": jnp.sum(step.option_length * ended) / num_options,
        "subgoal_success": jnp.sum(step.reached * ended) / num_options,
        "intrinsic_return": jnp.sum(step.ll_reward) / num_options,
        "env_steps": ts.update * steps_per_update,
        "update": ts.update,
    }
    for e, name in enumerate(space.selector_names):
        metrics[f"selector/{name}"] = jnp.mean((step.selector == e).astype(jnp.float32))
    finite = all_finite((ll_sgd, hl_sgd, ts.hl_params, ts.ll_params))
    metrics["nonfinite"] = jnp.logical_not(finite).astype(jnp.int32)
    return metrics


def eval_policy(config: TrainConfig, greedy: bool, full_body: int) -> EvalPolicy:
    """HRL4IN's two levels for the evaluator; `params` is `(hl_params, ll_params)`."""

    def option_info(memory: HRLMemory, acted: HRLAct):
        options = memory.options
        return {
            "selector": options.selector,
            "subgoal": options.subgoal_abs,
            "decision": acted.ll.reset,  # an option starts: the LL restarts
        }

    return agent_policy(hrl_agent(make_setup(config), greedy), option_info)


ENTRY = LearnerEntry(
    learner=learner,
    eval_policy=eval_policy,
    policy_params=lambda ts: (ts.hl_params, ts.ll_params),
)
