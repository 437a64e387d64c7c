"""The policies an evaluation runs: learned ones (flat PPO, HRL4IN) and plain callables.

An `EvalPolicy` is three pure functions over a batch of envs. `params` is the traced part (one
seed's network parameters; the evaluation vmaps over seeds), everything else is static. The
learned policies act through the learners' own step functions (`rl.rollout.act`,
`rl.hrl_rollout.act_hrl`, `rl.options.advance`), sampling or, with `greedy`, taking modes.

`act` returns, besides the env action, per env: the embodiment `selector` in use, the option's
absolute `subgoal` (`[N, 0]` for flat policies) and whether an option starts here (`decision`).
`observe` sees the step's outcome and returns whether the option ended (`option_end`) and
whether its subgoal was reached (`reached`). Flat policies act with the whole body: their selector
is the last one (base+arm), and they have no options.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.core import State
from hrl4in_jax.learners.env_factory import make_env, make_network
from hrl4in_jax.learners.hrl4in import make_setup
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.rl import options as opts
from hrl4in_jax.rl.hrl_rollout import HRLCarry, HRLSetup, act_hrl
from hrl4in_jax.rl.rollout import act

Info = dict[str, jax.Array]


class EvalPolicy(NamedTuple):
    """`init(params, first) -> carry`; `act(params, carry, state, key) -> (carry, action, info)`;
    `observe(params, carry, next_state) -> (carry, info)`; all over a batch `[N]` of envs."""

    init: Callable[[Any, State], Any]
    act: Callable[[Any, Any, State, jax.Array], tuple[Any, jax.Array, Info]]
    observe: Callable[[Any, Any, State], tuple[Any, Info]]


def whole_body_info(num_envs: int, full_body: int) -> Info:
    """`act`'s info of a policy without options that always uses the whole body."""
    return {
        "selector": jnp.full((num_envs,), full_body, jnp.int32),
        "subgoal": jnp.zeros((num_envs, 0), jnp.float32),
        "decision": jnp.zeros((num_envs,), bool),
    }


def _no_options(params: Any, carry: Any, state: State) -> tuple[Any, Info]:
    none = jnp.zeros_like(state.terminated)
    return carry, {"option_end": none, "reached": none}


def callable_policy(fn: Callable[[State, jax.Array], jax.Array], full_body: int) -> EvalPolicy:
    """A memoryless whole-body policy from `fn(state [N], key) -> action [N, ...]` (e.g. the
    toy solver's optimal action, or a scripted expert)."""

    def act_fn(params, carry, state, key):
        return carry, fn(state, key), whole_body_info(state.reward.shape[0], full_body)

    return EvalPolicy(init=lambda params, first: (), act=act_fn, observe=_no_options)


def flat_policy(model: ActorCritic, greedy: bool, full_body: int) -> EvalPolicy:
    """Flat recurrent PPO; `params` are its network parameters."""

    def init(params, first):
        n = first.reward.shape[0]
        return model.initial_hidden(n), jnp.ones((n,), bool)

    def act_fn(params, carry, state, key):
        hidden, reset = carry
        hidden, _, _, action = act(model, params, hidden, state.obs, reset, key, greedy)
        info = whole_body_info(state.reward.shape[0], full_body)
        return (hidden, jnp.zeros_like(reset)), action, info

    return EvalPolicy(init=init, act=act_fn, observe=_no_options)


def hrl_policy(setup: HRLSetup, greedy: bool) -> EvalPolicy:
    """HRL4IN's two levels; `params` is `(hl_params, ll_params)`."""
    space = setup.space

    def init(params, first):
        n = first.reward.shape[0]
        hidden = setup.ll_model.initial_hidden(n)
        start = jnp.ones((n,), bool)
        options = opts.no_options(n, space.dim)
        return HRLCarry(None, hidden, hidden, start, options, None)  # env state: the loop's

    def act_fn(params, carry, state, key):
        hl_key, ll_key = jax.random.split(key)
        a = act_hrl(setup, *params, carry.replace(env_state=state), hl_key, ll_key, greedy)
        carry = carry.replace(
            ll_hidden=a.ll_hidden,
            hl_hidden=a.hl_hidden,
            episode_start=jnp.zeros_like(carry.episode_start),
            options=a.options,
        )
        info = {
            "selector": a.options.selector,
            "subgoal": a.options.subgoal_abs,
            "decision": a.decision,
        }
        return carry, a.env_action, info

    def observe(params, carry, state):
        x_next = space.achieved(state.obs)
        options, ended, reached = opts.advance(
            space, carry.options, x_next, state.done, setup.option_len
        )
        return carry.replace(options=options), {"option_end": ended, "reached": reached}

    return EvalPolicy(init=init, act=act_fn, observe=observe)


def learned_policy(config: TrainConfig, greedy: bool, full_body: int) -> EvalPolicy:
    """The policy that `config`'s learner trains."""
    if config.algo == "ppo":
        model = make_network(make_env(config.env).action_spec, config.network)
        return flat_policy(model, greedy, full_body)
    if config.algo == "hrl4in":
        return hrl_policy(make_setup(config), greedy)
    raise ValueError(f"algo: expected one of ppo, hrl4in to evaluate, got {config.algo!r}")


def policy_params(config: TrainConfig, train_state: Any) -> Any:
    """The network parameters `learned_policy` takes, from a learner's train state."""
    if config.algo == "hrl4in":
        return train_state.hl_params, train_state.ll_params
    return train_state.params
