"""The ToyEnv's typed config: its section `env.toy` of a training config."""

from __future__ import annotations

import dataclasses

from hrl4in_jax.envs.config_checks import check_non_negative_int, check_positive_int


@dataclasses.dataclass(frozen=True)
class ToyConfig:
    """The ToyEnv's options (`ToyEnv`, or `NearbyToyEnv` when `start_radius` is set)."""

    max_steps: int = 500
    """Time limit (truncation) in env steps."""
    global_map: bool = False
    """Add the paper's 11×11×4 map observation (fed to a conv encoder)."""
    shaped_reward: bool = False
    """Add the authors' optional potential-based shaping (0.1 per cell of progress)."""
    start_radius: int = 0
    """Reduced task: start 1 … r cells from the target, in its room (0: the paper's starts)."""

    def validate(self, prefix: str = "env.toy") -> None:
        """Raises ValueError naming the first invalid field."""
        check_positive_int(f"{prefix}.max_steps", self.max_steps)
        check_non_negative_int(f"{prefix}.start_radius", self.start_radius)
