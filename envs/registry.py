"""The env registry: every env by name, with its typed config, its constructor and its hooks.

Learners, evaluation, figures and the CLIs reach envs only through `ENVS`, so an env is a
folder plus one entry here. Each entry's module is imported on first use (the door env pulls
in MuJoCo), and gives an `EnvEntry`.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from hrl4in_jax import xla_flags
from hrl4in_jax.envs.core import Env, State


@dataclasses.dataclass(frozen=True)
class EnvEntry:
    """One env: `make(its config) -> Env` and the hooks only it has.

    - `pose(env, env_state) -> {name: array}`: what an evaluation trajectory keeps per step.
    - `cached_reset`: learners wrap it in `AutoReset(cached=True)` (its reset costs about a step).
    - `fixed_starts(env, key) -> State`: every start in index order, the default evaluation set
      (None: `default_episodes` random starts); `optimal_lengths()` the best episode length of
      each fixed start, if known.
    - `first_true`: boolean step metrics whose first time an evaluation records (the task's
      stages, e.g. grasp, door open, success).
    - `figures`: the module with the env's own figures (imported on use).
    - `cpu_compiler_options`: XLA options for the programs that step this env, on the CPU with
      the jaxlib versions `xla_flags.cpu_program_options` names (`compiler_options(name)`).
    """

    make: Callable[[Any], Env]
    pose: Callable[[Env, Any], dict[str, jax.Array]]
    cached_reset: bool = False
    fixed_starts: Callable[[Env, jax.Array], State] | None = None
    optimal_lengths: Callable[[], np.ndarray] | None = None
    default_episodes: int = 100
    first_true: tuple[str, ...] = ()
    figures: str | None = None
    cpu_compiler_options: tuple[tuple[str, Any], ...] = ()

    def figure_module(self) -> Any:
        if self.figures is None:
            raise ValueError("figures: this env has no figures of its own")
        return importlib.import_module(self.figures)


_ENTRY_MODULES = {
    "toy": "hrl4in_jax.envs.toy.entry",
    "door": "hrl4in_jax.envs.door.entry",
    "point": "hrl4in_jax.envs.point.entry",
}
ENV_NAMES = tuple(_ENTRY_MODULES)


def entry(name: str) -> EnvEntry:
    """The registry entry of env `name`; a one-line ValueError for an unknown name."""
    if name not in _ENTRY_MODULES:
        raise ValueError(f"env.name: expected one of {', '.join(ENV_NAMES)}, got {name!r}")
    return importlib.import_module(_ENTRY_MODULES[name]).ENTRY


def make(name: str, config: Any) -> Env:
    """The unwrapped env `name` built from its typed config."""
    return entry(name).make(config)


def compiler_options(name: str) -> dict[str, Any] | None:
    """`jax.jit`'s `compiler_options` for a program that steps env `name` (None: XLA's)."""
    return xla_flags.cpu_program_options(entry(name).cpu_compiler_options)


def jit(name: str, fun: Callable, **jit_kwargs: Any) -> Any:
    """`jax.jit(fun, ...)` for a program that steps env `name`, with its `compiler_options`."""
    return jax.jit(fun, compiler_options=compiler_options(name), **jit_kwargs)
