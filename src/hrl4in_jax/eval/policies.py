"""The policies an evaluation runs: a learner's trained one, or a plain callable.

Learned policies come from the learner registry (flat PPO and HRL4IN run the agents they train
with, `rl.agent.Agent`, through `learners.api.agent_policy`; HAC its own step functions);
`callable_policy` wraps a memoryless function such as the toy solver or a scripted expert. Both
are `learners.api.EvalPolicy`s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.core import State
from hrl4in_jax.learners import registry
from hrl4in_jax.learners.api import EvalPolicy, whole_body_info
from hrl4in_jax.rl.agent import no_options


def callable_policy(fn: Callable[[State, jax.Array], jax.Array], full_body: int) -> EvalPolicy:
    """A memoryless whole-body policy from `fn(state [N], key) -> action [N, ...]` (e.g. the
    toy solver's optimal action, or a scripted expert)."""

    def act_fn(params, carry, state, key):
        return carry, fn(state, key), whole_body_info(state.reward.shape[0], full_body)

    return EvalPolicy(init=lambda params, first: (), act=act_fn, observe=no_options)


def learned_policy(config: TrainConfig, greedy: bool, full_body: int) -> EvalPolicy:
    """The policy that `config`'s learner trains."""
    return registry.entry(config.algo).eval_policy(config, greedy, full_body)


def policy_params(config: TrainConfig, train_state: Any) -> Any:
    """The network parameters `learned_policy` takes, from a learner's train state."""
    return registry.entry(config.algo).policy_params(train_state)
