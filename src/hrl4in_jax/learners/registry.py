"""The learner registry: every algo by name, with its learner, evaluation policy and params.

The CLIs, the run loader and the evaluator reach learners only through `entry(algo)`, so a new
learner is one module defining `ENTRY` plus one line in `_MODULES`. Modules are imported on use.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from typing import Any

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.learners.api import EvalPolicy, Learner


@dataclasses.dataclass(frozen=True)
class LearnerEntry:
    """`learner(config) -> Learner`; `eval_policy(config, greedy, full_body) -> EvalPolicy`
    (the trained policy, sampling or with `greedy` taking modes; `full_body` is the selector a
    policy without one reports); `policy_params(train_state)` the params `eval_policy` takes."""

    learner: Callable[[TrainConfig], Learner]
    eval_policy: Callable[[TrainConfig, bool, int], EvalPolicy]
    policy_params: Callable[[Any], Any]


_MODULES = {
    "ppo": "hrl4in_jax.learners.ppo",
    "hrl4in": "hrl4in_jax.learners.hrl4in",
    "hac": "hrl4in_jax.learners.hac",
}


def entry(algo: str) -> LearnerEntry:
    """The registry entry of `algo`; a one-line ValueError for an unknown one."""
    if algo not in _MODULES:
        raise ValueError(f"algo: expected one of {', '.join(_MODULES)}, got {algo!r}")
    return importlib.import_module(_MODULES[algo]).ENTRY


def make_learner(config: TrainConfig) -> Learner:
    """The learner that `config.algo` names, built for `config`."""
    return entry(config.algo).learner(config)
