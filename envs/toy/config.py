"""The ToyEnv's typed config: its section `env.toy` of a training config."""

from __future__ import annotations

import dataclasses

from hrl4in_jax.envs.config_checks import (
    check_finite,
    check_non_negative_int,
    check_positive_int,
)


@dataclasses.dataclass(frozen=True)
class ToyConfig:
    """The ToyEnv's options (`ToyEnv`, or `NearbyToyEnv` when `start_radius` is set)."""

    max_steps: int = 500
    """Time limit (truncation) in env steps."""
    global_map: bool = False
    """Add the paper's 11×11×4 map observation (fed to a conv encoder)."""
    shaped_reward: bool = False
    """Add the authors' optional potential-based shaping, (φ_prev − φ_new) / φ0 per step: φ the
    cells and door states still to go, φ0 its value at the episode's start; 1 in all over a
    successful episode."""
    shaping_per_cell: float = 0.0
    """Add our shaping, not the authors': this reward per cell (or door state) of progress, the
    drop of the same φ (0 = off; the small HRL4IN toy presets use 0.1). Not with
    `shaped_reward`."""
    start_radius: int = 0
    """Reduced task: start 1 … r cells from the target, in its room (0: the paper's starts)."""

    def validate(self, prefix: str = "env.toy") -> None:
        """Raises ValueError naming the first invalid field."""
        check_positive_int(f"{prefix}.max_steps", self.max_steps)
        check_shaping(self.shaped_reward, self.shaping_per_cell, f"{prefix}.")
        check_non_negative_int(f"{prefix}.start_radius", self.start_radius)


def check_shaping(shaped_reward: bool, shaping_per_cell: float, prefix: str = "") -> None:
    """One-line ValueError for a negative or non-finite `shaping_per_cell`, or for it with
    `shaped_reward` on: the two shapings are alternatives."""
    name = f"{prefix}shaping_per_cell"
    check_finite(name, shaping_per_cell)
    if shaping_per_cell < 0:
        raise ValueError(f"{name}: expected a non-negative number, got {shaping_per_cell!r}")
    if shaped_reward and shaping_per_cell:
        raise ValueError(
            f"{name}: expected 0 while {prefix}shaped_reward (the authors' shaping) is on, "
            f"got {shaping_per_cell!r}; switch one of the two off"
        )
