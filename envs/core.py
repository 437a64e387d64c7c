"""The env API shared by every environment: a pure-functional `Env` over a `State` dataclass.

`reset(key) -> State` and `step(state, action) -> State` are pure jax functions, so `jax.jit`,
`jax.vmap` and `lax.scan` compose over them. Termination (the task ended) and truncation (a time
limit cut it) are kept apart so learners can bootstrap correctly. Envs are written for one
unbatched env; batches come from `jax.vmap`.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct


@struct.dataclass
class State:
    """One env's (or a batch of envs') state after a reset or a step.

    `env_state` holds the env's own dynamics state (grid pose, MJX data, ...); `obs` is a dict of
    arrays; `reward`, `terminated`, `truncated` describe the step that produced this state;
    `metrics` hold per-step scalars for logging and `info` anything else (the RNG key, the
    auto-reset wrapper's final observation).
    """

    env_state: Any
    obs: dict[str, jax.Array]
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    metrics: dict[str, jax.Array] = struct.field(default_factory=dict)
    info: dict[str, Any] = struct.field(default_factory=dict)

    @property
    def done(self) -> jax.Array:
        """True where the episode ended, by termination or truncation."""
        return jnp.logical_or(self.terminated, self.truncated)


@dataclasses.dataclass(frozen=True)
class Box:
    """A real- or integer-valued array with elementwise bounds."""

    shape: tuple[int, ...]
    dtype: Any
    low: float | np.ndarray
    high: float | np.ndarray

    def contains(self, x: Any) -> bool:
        x = np.asarray(x)
        return (
            x.shape == self.shape and bool(np.all(x >= self.low)) and bool(np.all(x <= self.high))
        )


@dataclasses.dataclass(frozen=True)
class MultiDiscrete:
    """A vector of independent categorical choices; branch i takes values 0 … nvec[i]-1."""

    nvec: tuple[int, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self.nvec),)

    @property
    def dtype(self) -> Any:
        return jnp.int32


ActionSpec = Box | MultiDiscrete


def select_envs(mask: jax.Array, a: Any, b: Any) -> Any:
    """Per-env `where` over matching pytrees: `a` where `mask` (leading env axes), else `b`;
    the mask broadcasts over each leaf's trailing dims."""

    def pick(x, y):
        return jnp.where(jnp.reshape(mask, mask.shape + (1,) * (x.ndim - mask.ndim)), x, y)

    return jax.tree.map(pick, a, b)


def validate_action(spec: ActionSpec, action: Any, name: str = "action") -> None:
    """Eagerly checks an action against its spec; raises ValueError with a one-line reason."""
    arr = np.asarray(action)
    if arr.shape != spec.shape:
        raise ValueError(f"{name}: expected shape {spec.shape}, got {arr.shape}")
    if isinstance(spec, MultiDiscrete):
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{name}: expected an integer dtype, got {arr.dtype}")
        bad = np.flatnonzero((arr < 0) | (arr >= np.asarray(spec.nvec)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"{name}[{i}]: expected an integer in [0, {spec.nvec[i] - 1}], got {int(arr[i])}"
            )
    else:
        if not np.issubdtype(arr.dtype, np.floating):
            raise ValueError(f"{name}: expected a floating dtype, got {arr.dtype}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected finite values, got {arr.tolist()}")
        if not spec.contains(arr):
            raise ValueError(
                f"{name}: expected values in [{spec.low}, {spec.high}], got {arr.tolist()}"
            )


class Env(abc.ABC):
    """A pure-functional environment. Subclasses implement `reset`, `step` and the specs."""

    @abc.abstractmethod
    def reset(self, key: jax.Array) -> State:
        """Samples a start state."""

    @abc.abstractmethod
    def step(self, state: State, action: jax.Array) -> State:
        """Advances one step; inside jit, out-of-range actions are clipped (see each env)."""

    @property
    @abc.abstractmethod
    def observation_spec(self) -> dict[str, Box]:
        """Shapes, dtypes and bounds of each entry of `State.obs`."""

    @property
    @abc.abstractmethod
    def action_spec(self) -> ActionSpec:
        """Shape, dtype and bounds of the action `step` takes."""

    @property
    def unwrapped(self) -> Env:
        return self

    def validate(self, action: Any) -> None:
        """Eager check of one unbatched action; raises ValueError naming what is wrong."""
        validate_action(self.action_spec, action)

    def checked_step(self, state: State, action: Any) -> State:
        """`step` after `validate`: the eager path for users who want errors, not clipping."""
        self.validate(action)
        return self.step(state, jnp.asarray(action))


class Wrapper(Env):
    """Delegates everything to an inner env; subclasses override what they change."""

    def __init__(self, env: Env):
        self.env = env

    def reset(self, key: jax.Array) -> State:
        return self.env.reset(key)

    def step(self, state: State, action: jax.Array) -> State:
        return self.env.step(state, action)

    @property
    def observation_spec(self) -> dict[str, Box]:
        return self.env.observation_spec

    @property
    def action_spec(self) -> ActionSpec:
        return self.env.action_spec

    @property
    def unwrapped(self) -> Env:
        return self.env.unwrapped

    def __getattr__(self, name: str) -> Any:
        if name == "env":
            raise AttributeError(name)
        return getattr(self.env, name)


@dataclasses.dataclass(frozen=True)
class HRLDefaults:
    """An env's own defaults for a two-level learner, used where the config leaves them unset."""

    option_len: int  # T: the most LL steps an option lasts
    subgoal_init_std: tuple[float, ...]  # the HL subgoal Gaussian's initial std, per dim
    subgoal_min_std: tuple[float, ...]  # its std floor, per dim


@dataclasses.dataclass(frozen=True)
class SubgoalSpace:
    """An env's side of a two-level learner: where subgoals live and what the selector masks.

    Points are arrays `[..., dim]` in the env's normalised units. Selector value e picks
    `action_masks[e]` (which command components pass) and `subgoal_masks[e]` (which subgoal
    components count). `potential` is the env's own LL potential (the authors' form), if any.
    `distance_scale` converts a subgoal-space distance into the units the `paper` intrinsic
    reward is stated in (the door env: metres per normalised unit; the toy: 1).
    """

    dim: int
    half_range: float | tuple[float, ...]  # the HL's relative subgoal mean lies in ±half_range
    selector_names: tuple[str, ...]
    action_masks: np.ndarray  # [E, action components]
    subgoal_masks: np.ndarray  # [E, dim]
    energy: np.ndarray  # [E] the paper's symbolic energy per step under each selector
    achieved: Callable[[dict[str, jax.Array]], jax.Array]  # obs -> x
    difference: Callable[[jax.Array, jax.Array], jax.Array]  # (x*, x) -> x* − x, wrapped
    relative: Callable[[jax.Array, dict[str, jax.Array]], jax.Array]  # (x*, obs) -> LL's view
    reached: Callable[[jax.Array, jax.Array, jax.Array], jax.Array]  # (x*, x, mask) -> bool
    mask_action: Callable[[jax.Array, jax.Array], jax.Array]  # (action, action mask) -> action
    defaults: HRLDefaults
    potential: Callable[[jax.Array, jax.Array, jax.Array], jax.Array] | None = None
    distance_scale: float = 1.0

    @property
    def num_selectors(self) -> int:
        return len(self.selector_names)
