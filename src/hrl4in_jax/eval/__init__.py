"""Batch evaluation: restore a run, run its policy on many episodes at once, summarise.

`load_run(run_dir)` → config and seed-vmapped train state; `evaluate_toy_all_starts(config,
train_state_one_seed, greedy)` → per-episode records and a summary over the 5184 toy starts;
`evaluate_learned` for N episodes of any env and of all seeds at once; `selector_usage_by_cell`
for the toy embodiment heatmap.
"""

from hrl4in_jax.eval.batch import (
    evaluate_learned,
    evaluate_policy,
    evaluate_run,
    evaluate_toy_all_starts,
    evaluation_env,
    selectors,
    solver_policy,
    take_seed,
)
from hrl4in_jax.eval.episodes import run_episodes
from hrl4in_jax.eval.policies import EvalPolicy, callable_policy, learned_policy, policy_params
from hrl4in_jax.eval.run_loading import LoadedRun, RunFolderError, load_run
from hrl4in_jax.eval.summary import selector_usage_by_cell, summarize, wilson_interval

__all__ = [
    "EvalPolicy",
    "LoadedRun",
    "RunFolderError",
    "callable_policy",
    "evaluate_learned",
    "evaluate_policy",
    "evaluate_run",
    "evaluate_toy_all_starts",
    "evaluation_env",
    "learned_policy",
    "load_run",
    "policy_params",
    "run_episodes",
    "selector_usage_by_cell",
    "selectors",
    "solver_policy",
    "summarize",
    "take_seed",
    "wilson_interval",
]
