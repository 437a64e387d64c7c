"""The point env's typed config: its section `env.point` of a training config."""

from __future__ import annotations

import dataclasses

from hrl4in_jax.envs.config_checks import check_finite, check_positive_int


@dataclasses.dataclass(frozen=True)
class PointConfig:
    """The point env's options; lengths are in the square's units (its side is 2)."""

    max_steps: int = 100
    """Time limit (truncation) in env steps."""
    speed: float = 0.1
    """The largest move per step along each axis (an action of ±1)."""
    goal_radius: float = 0.1
    """Success: the point within this distance of the goal (terminates the episode)."""

    def validate(self, prefix: str = "env.point") -> None:
        """Raises ValueError naming the first invalid field."""
        check_positive_int(f"{prefix}.max_steps", self.max_steps)
        for name in ("speed", "goal_radius"):
            value = getattr(self, name)
            check_finite(f"{prefix}.{name}", value)
            if value <= 0:
                raise ValueError(f"{prefix}.{name}: expected a number > 0, got {value!r}")
