"""Batch evaluation of trained policies: N episodes, or every one of an env's fixed starts.

The env is the config's env without the learners' wrappers (no auto-reset: each episode runs
once). Episodes start from `env.reset` with one key each, or, for an env with fixed starts (the
toy env's 5184), from each of them in index order. One jitted program runs the episodes of one
seed, or, vmapped over the parameters, of all seeds at once. Everything env-specific comes from
the env registry's hooks.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs import registry
from hrl4in_jax.envs.core import Env, State
from hrl4in_jax.eval.episodes import Records, run_episodes
from hrl4in_jax.eval.policies import learned_policy, policy_params
from hrl4in_jax.eval.run_loading import LoadedRun
from hrl4in_jax.eval.summary import FULL_BODY_ENERGY, seed_records, summarize
from hrl4in_jax.learners.api import EvalPolicy


def evaluation_env(config: TrainConfig) -> Env:
    """The config's env as the learner sees it, minus the auto-reset and statistics wrappers."""
    return registry.make(config.env.name, config.env.options)


def selectors(env: Env) -> tuple[tuple[str, ...], np.ndarray]:
    """Selector names and the symbolic energy per selector (one whole-body entry without any)."""
    space = getattr(env.unwrapped, "subgoal_space", None)
    if space is None:
        return ("whole body",), np.array([FULL_BODY_ENERGY], np.float32)
    return tuple(space.selector_names), np.asarray(space.energy, np.float32)


def first_states(env: Env, entry: registry.EnvEntry, key: jax.Array, episodes: int | None) -> State:
    """`episodes` random starts from `env.reset`, or (None) the env's fixed starts in order."""
    if episodes is None:
        if entry.fixed_starts is None:
            raise ValueError("episodes: this env has no fixed set of starts; pass N")
        return entry.fixed_starts(env, key)
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise ValueError(f"episodes: expected a positive integer, got {episodes!r}")
    return jax.vmap(env.reset)(jax.random.split(key, episodes))


def make_program(
    env: Env,
    policy: EvalPolicy,
    *,
    episodes: int | None,
    env_name: str,
    keep_trajectory: bool = False,
    seed_axis: bool = False,
) -> Callable[[Any, jax.Array], Records]:
    """The jitted `(params, key) -> records` of `policy` on `env` (see `episodes.run_episodes`).

    With `seed_axis` the leaves of `params` carry a leading seed axis, and so do the records.
    `env_name` names the registry entry that gives the starts and, when `keep_trajectory`, the
    trajectory's pose fields.
    """
    _, energy = selectors(env)
    entry = registry.entry(env_name)
    pose = functools.partial(entry.pose, env) if keep_trajectory else None
    max_steps = int(env.unwrapped.max_steps)

    def one_seed(p: Any, first: State, key: jax.Array) -> Records:
        return run_episodes(
            env,
            policy,
            p,
            first,
            key,
            max_steps=max_steps,
            energy_per_selector=energy,
            pose=pose,
            first_true=entry.first_true,
        )

    run = jax.vmap(one_seed, in_axes=(0, None, None)) if seed_axis else one_seed

    def program(params: Any, key: jax.Array) -> Records:
        reset_key, run_key = jax.random.split(key)
        return run(params, first_states(env, entry, reset_key, episodes), run_key)

    return registry.jit(env_name, program)


def evaluate_policy(
    env: Env, policy: EvalPolicy, params: Any, *, key: jax.Array, **options: Any
) -> dict[str, np.ndarray]:
    """Records of `policy` on `env` as numpy arrays; `options` as for `make_program`."""
    return jax.device_get(make_program(env, policy, **options)(params, key))


@functools.lru_cache(maxsize=16)
def _learned_program(
    config: TrainConfig, greedy: bool, episodes: int | None, keep_trajectory: bool, seed_axis: bool
) -> Callable[[Any, jax.Array], Records]:
    """One compiled program per (config, options), reused across keys and checkpoints."""
    env = evaluation_env(config)
    names, _ = selectors(env)
    policy = learned_policy(config, greedy, full_body=len(names) - 1)
    return make_program(
        env,
        policy,
        episodes=episodes,
        env_name=config.env.name,
        keep_trajectory=keep_trajectory,
        seed_axis=seed_axis,
    )


def evaluate_learned(
    config: TrainConfig,
    params: Any,
    greedy: bool,
    *,
    key: jax.Array | None = None,
    episodes: int | None = None,
    keep_trajectory: bool = False,
    seed_axis: bool = False,
) -> dict[str, np.ndarray]:
    """Records of the policy `config`'s learner trains, with `params` from `policy_params`."""
    program = _learned_program(config, greedy, episodes, keep_trajectory, seed_axis)
    key = jax.random.PRNGKey(0) if key is None else key
    return jax.device_get(program(params, key))


def evaluate_all_starts(
    config: TrainConfig,
    train_state: Any,
    greedy: bool,
    *,
    key: jax.Array | None = None,
    keep_trajectory: bool = True,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One seed's policy (an unbatched train state) on every fixed start of its env (the toy's
    5184): `(records, summary)`. Records are in start-index order and, where the env knows them,
    include each start's `optimal_length`."""
    records = evaluate_learned(
        config,
        policy_params(config, train_state),
        greedy,
        key=key,
        episodes=None,
        keep_trajectory=keep_trajectory,
    )
    optimal = _optimal_lengths(config, None)
    if optimal is not None:
        records["optimal_length"] = optimal
    names, _ = selectors(evaluation_env(config))
    stages = registry.entry(config.env.name).first_true
    return records, summarize(records, names, optimal, stages)


def _optimal_lengths(config: TrainConfig, episodes: int | None) -> np.ndarray | None:
    """The best length of each fixed start when all of them are evaluated and the env knows it."""
    entry = registry.entry(config.env.name)
    if episodes is not None or entry.optimal_lengths is None:
        return None
    return entry.optimal_lengths()


def take_seed(train_state: Any, seed: int) -> Any:
    """One seed's train state from a seed-vmapped one."""
    return jax.tree.map(lambda x: x[seed], train_state)


def evaluate_run(
    run: LoadedRun,
    greedy: bool,
    *,
    episodes: int | None = None,
    seed_index: int | None = None,
    key: jax.Array | None = None,
    keep_trajectory: bool = False,
) -> tuple[dict[str, np.ndarray], list[dict[str, Any]]]:
    """All seeds of a restored run at once (records `[S, N, ...]`), or one (`seed_index`).

    `episodes` None means the env's fixed starts where it has them, else its registry entry's
    `default_episodes`. Returns the records and one summary per evaluated seed.
    """
    config = run.config
    if seed_index is not None and not 0 <= seed_index < config.num_seeds:
        raise ValueError(
            f"seed_index: expected an integer in [0, {config.num_seeds - 1}], got {seed_index}"
        )
    entry = registry.entry(config.env.name)
    if episodes is None and entry.fixed_starts is None:
        episodes = entry.default_episodes
    state = run.train_state  # leaves [S, ...]
    if seed_index is not None:
        state = jax.tree.map(lambda x: x[seed_index : seed_index + 1], state)
    records = evaluate_learned(
        config,
        policy_params(config, state),
        greedy,
        key=key,
        episodes=episodes,
        keep_trajectory=keep_trajectory,
        seed_axis=True,
    )
    names, _ = selectors(evaluation_env(config))
    optimal = _optimal_lengths(config, episodes)
    num = records["success"].shape[0]
    one = lambda s: summarize(seed_records(records, s), names, optimal, entry.first_true)
    summaries = [one(s) for s in range(num)]
    return records, summaries
