"""The two-level rollout scan: HL (every step, kept at option starts), LL, env, options.

Per step: the HL acts on the observation with its own GRU, and its sample is kept with
`jnp.where` only where an option starts (a `decision`); the LL acts on the observation plus the
masked relative subgoal; the env receives the LL's command with masked components neutralised;
then the option advances and the LL is paid its intrinsic reward. The HL's GRU state moves only
at decisions and resets at episode starts; the LL's resets at every option start. The running
option's HL decision rides in the carry (`HLRecord`), for the update in which the option ends.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import Env, State, SubgoalSpace
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.hl_entries import HLRecord, record_step
from hrl4in_jax.rl.intrinsic import intrinsic_reward
from hrl4in_jax.rl.rollout import choose


@struct.dataclass
class HRLCarry:
    """What one rollout hands the next (an option may run on across the boundary)."""

    env_state: State  # batched over envs
    ll_hidden: jax.Array  # [N, G]
    hl_hidden: jax.Array  # [N, G], the HL's state after its last decision
    episode_start: jax.Array  # [N] bool, the current observation starts an episode
    options: opts.Options
    hl_record: HLRecord | None  # the running option's HL decision (None in evaluation)
    key: jax.Array


@struct.dataclass
class HRLTransition:
    """One step per env; stacked by the scan into leaves `[T, N, ...]`."""

    obs: dict[str, jax.Array]  # the env observation acted on
    ll_extra: dict[str, jax.Array]  # the LL's extra inputs (relative subgoal, masks)
    episode_start: jax.Array
    decision: jax.Array  # an option starts here: the HL entries count
    hl_action: tuple  # the HL's sample (relative subgoal, [selector])
    hl_log_prob: jax.Array
    hl_value: jax.Array
    hl_final_value: jax.Array  # HL value of the pre-reset final obs (truncation bootstrap)
    ll_action: jax.Array  # the LL's unmasked sample
    ll_log_prob: jax.Array
    ll_value: jax.Array
    ll_reward: jax.Array  # intrinsic
    option_end: jax.Array  # the LL's terminal flag
    reached: jax.Array
    selector: jax.Array
    option_length: jax.Array  # LL steps of the option so far, after this step
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict[str, jax.Array]


@struct.dataclass
class HRLSetup:
    """The static pieces of a two-level rollout."""

    env: Env = struct.field(pytree_node=False)
    space: SubgoalSpace = struct.field(pytree_node=False)
    hl_model: ActorCritic = struct.field(pytree_node=False)
    ll_model: ActorCritic = struct.field(pytree_node=False)
    use_selector: bool = struct.field(pytree_node=False)
    option_len: int = struct.field(pytree_node=False)
    intrinsic: str = struct.field(pytree_node=False)
    intrinsic_scale: float = struct.field(pytree_node=False)
    bootstrap_truncation: bool = struct.field(pytree_node=False)


def hl_selector(setup: HRLSetup, hl_action: tuple) -> jax.Array:
    """The embodiment selector of an HL sample ([N]); base+arm (the last) without a selector."""
    if setup.use_selector:
        return hl_action[1][..., 0]
    return jnp.full(hl_action[0].shape[:-1], setup.space.num_selectors - 1, jnp.int32)


def ll_observation(obs: dict[str, jax.Array], extra: dict[str, jax.Array]) -> dict:
    return {**obs, **extra}


@struct.dataclass
class HRLAct:
    """What the two-level agent does at one step, before the env moves (leaves `[N, ...]`)."""

    x: jax.Array  # where the agent is in subgoal space
    decision: jax.Array  # an option starts here
    hl_hidden: jax.Array  # the HL's state after this step (moved only at decisions)
    hl_action: tuple
    hl_dist: Any
    hl_value: jax.Array
    options: opts.Options  # with this step's new options started
    ll_extra: dict[str, jax.Array]
    ll_hidden: jax.Array
    ll_action: jax.Array  # the LL's unmasked action
    ll_dist: Any
    ll_value: jax.Array
    env_action: jax.Array  # the LL's action with masked components neutralised


def act_hrl(
    setup: HRLSetup,
    hl_params: Any,
    ll_params: Any,
    c: HRLCarry,
    hl_key: jax.Array,
    ll_key: jax.Array,
    greedy: bool = False,
) -> HRLAct:
    """The HL (kept where an option starts) and then the LL act on `c.env_state.obs`; with
    `greedy` both take their distributions' modes. Shared by the rollout and the evaluation."""
    space = setup.space
    obs = c.env_state.obs
    x = space.achieved(obs)
    decision = c.options.need_decision
    hl_hidden, hl_dist, hl_value = setup.hl_model.apply(
        hl_params, c.hl_hidden, obs, c.episode_start, decision
    )
    hl_action = choose(hl_dist, hl_key, greedy)
    options = opts.start(space, c.options, x, hl_action[0], hl_selector(setup, hl_action))

    extra = opts.ll_inputs(space, options, obs)
    ll_hidden, ll_dist, ll_value = setup.ll_model.apply(
        ll_params, c.ll_hidden, ll_observation(obs, extra), decision
    )
    ll_action = choose(ll_dist, ll_key, greedy)
    return HRLAct(
        x=x,
        decision=decision,
        hl_hidden=hl_hidden,
        hl_action=hl_action,
        hl_dist=hl_dist,
        hl_value=hl_value,
        options=options,
        ll_extra=extra,
        ll_hidden=ll_hidden,
        ll_action=ll_action,
        ll_dist=ll_dist,
        ll_value=ll_value,
        env_action=space.mask_action(ll_action, extra["action_mask"]),
    )


def collect_hrl(
    setup: HRLSetup, hl_params: Any, ll_params: Any, carry: HRLCarry, num_steps: int
) -> tuple[HRLCarry, HRLTransition]:
    """`num_steps` steps of the two-level agent in the (AutoReset-wrapped, vmapped) env, after
    the env's `refresh` (a cached auto-reset's fresh starts; otherwise the identity)."""
    env_step = jax.vmap(setup.env.step)
    carry = carry.replace(env_state=jax.vmap(setup.env.refresh)(carry.env_state))
    space = setup.space

    def step(c: HRLCarry, _):
        key, hl_key, ll_key = jax.random.split(c.key, 3)
        a = act_hrl(setup, hl_params, ll_params, c, hl_key, ll_key)
        state = env_step(c.env_state, a.env_action)

        final_obs = state.info["final_obs"]
        x_next = space.achieved(final_obs)
        reward_ll = intrinsic_reward(
            space,
            setup.intrinsic,
            a.options.subgoal_abs,
            a.x,
            x_next,
            a.ll_extra["subgoal_mask"],
            setup.intrinsic_scale,
        )
        options, ended, reached = opts.advance(
            space, a.options, x_next, state.done, setup.option_len
        )
        if setup.bootstrap_truncation:
            no_reset = jnp.zeros_like(c.episode_start)
            _, _, hl_final_value = setup.hl_model.apply(hl_params, a.hl_hidden, final_obs, no_reset)
        else:
            hl_final_value = jnp.zeros_like(a.hl_value)

        hl_log_prob = a.hl_dist.log_prob(a.hl_action)
        decided = HLRecord(
            obs=c.env_state.obs,
            hidden=c.hl_hidden,
            episode_start=c.episode_start,
            action=a.hl_action,
            log_prob=hl_log_prob,
            value=a.hl_value,
            reward=jnp.zeros_like(state.reward),
        )
        hl_record = record_step(c.hl_record, a.decision, decided, state.reward)
        transition = HRLTransition(
            obs=c.env_state.obs,
            ll_extra=a.ll_extra,
            episode_start=c.episode_start,
            decision=a.decision,
            hl_action=a.hl_action,
            hl_log_prob=hl_log_prob,
            hl_value=a.hl_value,
            hl_final_value=hl_final_value,
            ll_action=a.ll_action,
            ll_log_prob=a.ll_dist.log_prob(a.ll_action),
            ll_value=a.ll_value,
            ll_reward=reward_ll,
            option_end=ended,
            reached=reached,
            selector=options.selector,
            option_length=options.length,
            reward=state.reward,
            terminated=state.terminated,
            truncated=state.truncated,
            metrics=state.metrics,
        )
        new_carry = HRLCarry(state, a.ll_hidden, a.hl_hidden, state.done, options, hl_record, key)
        return new_carry, transition

    return jax.lax.scan(step, carry, None, length=num_steps)
