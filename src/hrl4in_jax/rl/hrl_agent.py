"""HRL4IN's two-level agent: HL (every step, kept at option starts), LL, options.

Per step: the HL acts on the observation with its own GRU, and its sample is kept with
`jnp.where` only where an option starts (a `decision`); the LL acts on the observation plus the
masked relative subgoal; the env receives the LL's command with masked components neutralised;
then the option advances and (in training) the LL is paid its intrinsic reward. The HL's GRU
state moves only at decisions and resets at episode starts; the LL's resets at every option
start. The running option's HL decision rides in the memory (`HLRecord`), for the update in
which the option ends.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import Env, State, SubgoalSpace
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.agent import Agent, Info, batch_size
from hrl4in_jax.rl.flat_agent import PolicyStep, policy_step, truncation_value
from hrl4in_jax.rl.hl_entries import HLRecord, record_decision, record_reward
from hrl4in_jax.rl.intrinsic import intrinsic_reward


@struct.dataclass
class HRLSetup:
    """The static pieces of the two-level agent and its env."""

    env: Env = struct.field(pytree_node=False)
    space: SubgoalSpace = struct.field(pytree_node=False)
    hl_model: ActorCritic = struct.field(pytree_node=False)
    ll_model: ActorCritic = struct.field(pytree_node=False)
    use_selector: bool = struct.field(pytree_node=False)
    option_len: int = struct.field(pytree_node=False)
    intrinsic: str = struct.field(pytree_node=False)
    intrinsic_scale: float = struct.field(pytree_node=False)
    bootstrap_truncation: bool = struct.field(pytree_node=False)


@struct.dataclass
class HRLMemory:
    """The two-level agent's memory (leaves `[N, ...]`); an option may run on across rollouts."""

    ll_hidden: jax.Array  # [N, G]
    hl_hidden: jax.Array  # [N, G], the HL's state after its last decision
    episode_start: jax.Array  # [N] bool, the next observation starts an episode
    options: opts.Options
    hl_record: HLRecord  # the running option's HL decision


@struct.dataclass
class HRLAct:
    """What the two-level agent did at one step, before the env moved (leaves `[N, ...]`)."""

    x: jax.Array  # [N, D] where the agent was in subgoal space
    hl: PolicyStep  # reset: an episode start; its sample counts only at decisions
    ll_extra: dict[str, jax.Array]  # the LL's extra inputs (relative subgoal, masks)
    ll: PolicyStep  # reset: a decision (an option starts); action: the unmasked sample


@struct.dataclass
class HRLStep:
    """The HRL4IN learner's data of one step (leaves `[N, ...]`)."""

    ll_extra: dict[str, jax.Array]
    hl: PolicyStep
    hl_final_value: jax.Array  # HL value of the pre-reset final obs (truncation bootstrap)
    ll: PolicyStep
    ll_reward: jax.Array  # intrinsic
    option_end: jax.Array  # the LL's terminal flag
    reached: jax.Array
    selector: jax.Array
    option_length: jax.Array  # LL steps of the option so far, after this step

    @property
    def decision(self) -> jax.Array:
        """An option starts here: the HL entries count, the LL's state resets."""
        return self.ll.reset


def hl_selector(setup: HRLSetup, hl_action: tuple) -> jax.Array:
    """The embodiment selector of an HL sample ([N]); base+arm (the last) without a selector."""
    if setup.use_selector:
        return hl_action[1][..., 0]
    return jnp.full(hl_action[0].shape[:-1], setup.space.num_selectors - 1, jnp.int32)


def ll_observation(obs: dict[str, jax.Array], extra: dict[str, jax.Array]) -> dict:
    return {**obs, **extra}


def hrl_agent(setup: HRLSetup, greedy: bool = False) -> Agent:
    """The two levels as an agent; `params` is `(hl_params, ll_params)`. With `greedy` both take
    their distributions' modes."""
    space = setup.space

    def init(params: Any, obs: dict[str, jax.Array]) -> HRLMemory:
        hl_params, _ = params
        n = batch_size(obs)
        hidden = setup.ll_model.initial_hidden(n)
        start = jnp.ones((n,), bool)
        _, hl_dist, hl_value = setup.hl_model.apply(hl_params, hidden, obs, start)
        zeros = jnp.zeros_like(hl_value)
        no_record = HLRecord(  # in place of a running option's decision: none is carried yet
            obs=obs,
            hidden=hidden,
            reset=start,
            action=jax.tree.map(jnp.zeros_like, hl_dist.mode()),
            log_prob=zeros,
            value=zeros,
            reward=zeros,
        )
        return HRLMemory(hidden, hidden, start, opts.no_options(n, space.dim), no_record)

    def act(params, m: HRLMemory, obs, keys):
        """The HL (kept where an option starts) and then the LL act on `obs`."""
        hl_params, ll_params = params
        hl_key, ll_key = keys
        x = space.achieved(obs)
        decision = m.options.need_decision
        hl_hidden, hl = policy_step(
            setup.hl_model, hl_params, m.hl_hidden, obs, m.episode_start, hl_key, greedy, decision
        )
        options = opts.start(space, m.options, x, hl.action[0], hl_selector(setup, hl.action))
        extra = opts.ll_inputs(space, options, obs)
        ll_obs = ll_observation(obs, extra)
        ll_hidden, ll = policy_step(
            setup.ll_model, ll_params, m.ll_hidden, ll_obs, decision, ll_key, greedy
        )
        decided = HLRecord(
            obs=obs,
            hidden=m.hl_hidden,
            reset=hl.reset,
            action=hl.action,
            log_prob=hl.log_prob,
            value=hl.value,
            reward=jnp.zeros_like(hl.value),
        )
        memory = HRLMemory(
            ll_hidden=ll_hidden,
            hl_hidden=hl_hidden,
            episode_start=jnp.zeros_like(m.episode_start),
            options=options,
            hl_record=record_decision(m.hl_record, decision, decided),
        )
        action = space.mask_action(ll.action, extra["action_mask"])
        return memory, action, HRLAct(x=x, hl=hl, ll_extra=extra, ll=ll)

    def observe(params, m: HRLMemory, ended: State):
        x_next = space.achieved(ended.obs)
        options, option_end, reached = opts.advance(
            space, m.options, x_next, ended.done, setup.option_len
        )
        memory = m.replace(options=options, hl_record=record_reward(m.hl_record, ended.reward))
        return memory, {"option_end": option_end, "reached": reached}

    def transition(params, m: HRLMemory, acted: HRLAct, info: Info, ended: State):
        hl_params, _ = params
        ll_reward = intrinsic_reward(
            space,
            setup.intrinsic,
            m.options.subgoal_abs,
            acted.x,
            space.achieved(ended.obs),
            acted.ll_extra["subgoal_mask"],
            setup.intrinsic_scale,
        )
        hl_final_value = truncation_value(
            setup.hl_model, hl_params, m.hl_hidden, ended, setup.bootstrap_truncation
        )
        step = HRLStep(
            ll_extra=acted.ll_extra,
            hl=acted.hl,
            hl_final_value=hl_final_value,
            ll=acted.ll,
            ll_reward=ll_reward,
            option_end=info["option_end"],
            reached=info["reached"],
            selector=m.options.selector,
            option_length=m.options.length,
        )
        return m.replace(episode_start=ended.done), step

    return Agent(num_keys=2, init=init, act=act, observe=observe, transition=transition)
