"""The agent interface that both the training rollout and the evaluator step.

An agent acts on a batch `[N]` of envs and carries its own `memory` from step to step (recurrent
states, running options). Training and evaluation move the memory through the same `act` and
`observe`; only the training rollout, whose envs auto-reset, calls `transition` as well.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import State

Info = dict[str, jax.Array]


class Agent(NamedTuple):
    """Four pure functions over a batch of envs; `params` is the traced part (network params).

    `init(params, obs) -> memory`: every env at an episode's start (`obs` leaves `[N, ...]`).
    `act(params, memory, obs, keys) -> (memory, action, acted)`: the action on `obs` from
    `num_keys` PRNG keys; `acted` is what the step's later functions (and the evaluator) read.
    `observe(params, memory, ended) -> (memory, info)`: after the env step, `ended` the state it
    ended in (the pre-reset observation); `info` says per env whether an option ended
    (`option_end`) and reached its subgoal (`reached`).
    `transition(params, memory, acted, info, ended) -> (memory, step)`: the learner's data of
    the step (`step`), and the memory with an episode starting where `ended.done`.
    """

    num_keys: int
    init: Callable[[Any, dict[str, jax.Array]], Any]
    act: Callable[[Any, Any, dict[str, jax.Array], tuple[jax.Array, ...]], tuple[Any, Any, Any]]
    observe: Callable[[Any, Any, State], tuple[Any, Info]]
    transition: Callable[[Any, Any, Any, Info, State], tuple[Any, Any]]


def no_options(params: Any, memory: Any, ended: State) -> tuple[Any, Info]:
    """`observe` of an agent or policy without options: the memory stays, no option ends."""
    none = jnp.zeros_like(ended.terminated)
    return memory, {"option_end": none, "reached": none}


def batch_size(obs: dict[str, jax.Array]) -> int:
    """N, the leading axis of a batch of observations."""
    return jax.tree.leaves(obs)[0].shape[0]
