# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Evaluating a trained policy
#
# Restores a run folder, evaluates every seed at once with one jitted batch evaluation (on the
# toy env: all 5184 starts), and shows the summary table, the learning curves, the embodiment
# usage by cell and an episode with its subgoals. Set `RUN_DIR` (or the environment variable
# `HRL4IN_RUN_DIR`) to a run folder made by `python -m hrl4in_jax.train`; without one, the
# notebook first trains a tiny toy HRL4IN run (about a minute on a CPU), which shows the
# pipeline rather than a good policy. Nothing in the run folder is written.

# %%
import os
import tempfile

import numpy as np
from IPython.display import display
from matplotlib_inline.backend_inline import set_matplotlib_formats

from hrl4in_jax import plots, train, xla_flags
from hrl4in_jax.eval import (
    evaluate_all_starts,
    evaluate_run,
    evaluation_env,
    load_run,
    selectors,
    take_seed,
)
from hrl4in_jax.eval.summary import seed_records
from hrl4in_jax.evaluate import table

xla_flags.apply()  # the package's XLA flags (deterministic GPU ops), before any jax work
set_matplotlib_formats("png")  # figures are built without pyplot; show them as PNG

# %% tags=["parameters"]
RUN_DIR = None  # a run folder; None: train a tiny toy run first
DOOR_RUN_DIR = None  # a door-env run folder, for the last section
GREEDY = True  # modes of the policy's distributions instead of samples

# %%
RUN_DIR = os.environ.get("HRL4IN_RUN_DIR", RUN_DIR)
DOOR_RUN_DIR = os.environ.get("HRL4IN_DOOR_RUN_DIR", DOOR_RUN_DIR)

# %% [markdown]
# ## The run
# Without a run folder: 2 seeds of HRL4IN with a small GRU, 8 updates of 32 envs × 16 steps,
# on the toy env with a 32-step time limit (the optimum is at most 23 steps) so that episodes
# finish within the short rollouts.

# %%
if RUN_DIR is None:
    RUN_DIR = os.path.join(tempfile.mkdtemp(), "toy-hrl4in-tiny")
    args = ["toy-hrl4in", "--run-dir", RUN_DIR, "--progress", "off", "--no-log-tensorboard"]
    args += ["--network.hidden-size", "16", "--network.gru-size", "16", "--num-seeds", "2"]
    args += [
        "--env.toy.max-steps",
        "32",
        "--num-envs",
        "32",
        "--num-steps",
        "16",
        "--total-env-steps",
        "4096",
    ]
    args += ["--chunk-updates", "2", "--ppo.num-minibatches", "4", "--hrl.hl.num-minibatches", "4"]
    assert train.main(args) == 0
run = load_run(RUN_DIR)
print(
    f"{run.preset}: {run.config.algo} on {run.config.env.name}, {run.config.num_seeds} seeds, "
    f"checkpoint at update {run.step}"
)

# %% [markdown]
# ## Summary over all seeds
# Success rate with its 95 % Wilson interval, mean episode length and (toy, all starts) its
# ratio to the BFS optimum over the successful episodes' starts, return, energy-saving
# 1 − energy / (2 × length), mean option length, subgoal success and the selector usage.

# %%
records, summaries = evaluate_run(run, GREEDY)
print(table(summaries, list(range(run.config.num_seeds))))

# %% [markdown]
# ## Learning curves (mean over seeds, 95 % band)

# %%
display(plots.learning_curves({run.preset: run.path}))

# %% [markdown]
# ## The best seed: embodiment usage by cell and one episode
# Toy env only. The heatmap gives, for each cell, the probability of each selector over the
# steps taken from it; the episode is split where the selector changes.

# %%
if run.config.env.name == "toy":
    toy_figures = plots.env_figures("toy")
    best = int(np.argmax([s["success_rate"] for s in summaries]))
    one_seed = take_seed(run.train_state, best)
    toy_records, toy_summary = evaluate_all_starts(run.config, one_seed, GREEDY)
    names, _ = selectors(evaluation_env(run.config))
    usage = toy_figures.selector_usage_by_cell(toy_records)
    display(toy_figures.selector_heatmap(usage, names, title=f"seed {best}"))
    success = toy_records["success"]
    lengths = np.where(success, toy_records["length"], np.iinfo(np.int32).max)
    episode = int(np.argmin(lengths)) if success.any() else 0
    display(toy_figures.toy_trajectory_phases(toy_records, episode, names))

# %% [markdown]
# ## Door env: where the selector is used, and one episode in four phases
# With a door-env run folder: the base positions of 100 episodes coloured by selector, on the
# room layout (the paper's scatter), and the first successful episode (else the first) split
# into approach, grasp and pull, doorway, goal.

# %%
if DOOR_RUN_DIR is not None:
    door = load_run(DOOR_RUN_DIR)
    door_records, door_summaries = evaluate_run(
        door, GREEDY, episodes=100, seed_index=0, keep_trajectory=True
    )
    print(table(door_summaries, [0]))
    door_figures = plots.env_figures("door")
    one = seed_records(door_records, 0)
    display(door_figures.selector_scatter(one))
    solved = np.flatnonzero(one["success"])
    display(door_figures.phase_trajectory(one, int(solved[0]) if solved.size else 0))
