"""Batch evaluation: restore a run, run its policy on many episodes at once, summarise.

`load_run(run_dir)` → config and seed-vmapped train state; `evaluate_run` for every seed of a
run at once; `evaluate_all_starts(config, train_state_one_seed, greedy)` → per-episode records
and a summary over an env's fixed starts (the toy's 5184); `evaluate_learned` for N episodes of
any env. Env-specific summaries and figures come from the env registry.
"""

from hrl4in_jax.binomial import wilson_interval
from hrl4in_jax.eval.batch import (
    evaluate_all_starts,
    evaluate_learned,
    evaluate_policy,
    evaluate_run,
    evaluation_env,
    selectors,
    take_seed,
)
from hrl4in_jax.eval.episodes import run_episodes
from hrl4in_jax.eval.policies import callable_policy, learned_policy, policy_params
from hrl4in_jax.eval.run_loading import LoadedRun, RunFolderError, load_run
from hrl4in_jax.eval.summary import summarize
from hrl4in_jax.learners.api import EvalPolicy

__all__ = [
    "EvalPolicy",
    "LoadedRun",
    "RunFolderError",
    "callable_policy",
    "evaluate_all_starts",
    "evaluate_learned",
    "evaluate_policy",
    "evaluate_run",
    "evaluation_env",
    "learned_policy",
    "load_run",
    "policy_params",
    "run_episodes",
    "selectors",
    "summarize",
    "take_seed",
    "wilson_interval",
]
