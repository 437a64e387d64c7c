"""The door env's typed config: its section `env.door` of a training config."""

from __future__ import annotations

import dataclasses

from hrl4in_jax.envs.config_checks import check_finite, check_positive_int
from hrl4in_jax.envs.door import constants as C


@dataclasses.dataclass(frozen=True)
class DoorConfig:
    """The door env's options. Reward weights are signed as they enter the reward (the paper's:
    30 success + 2 progress − 0.001 energy − 0.01 collision); an ablation sets one to 0."""

    max_steps: int = C.MAX_EPISODE_STEPS
    """Time limit (truncation) in env steps of 0.1 s."""
    depth_resolution: int | None = C.DEFAULT_DEPTH_RESOLUTION
    """Side of the square depth image in pixels; None: no depth observation."""
    stage_bonus: bool = False
    """Pay +15 whenever the task phase advances (a copy of the authors' iGibson env did)."""
    reward_success: float = C.REWARD_WEIGHTS["success"]
    reward_progress: float = C.REWARD_WEIGHTS["progress"]
    reward_energy: float = C.REWARD_WEIGHTS["energy"]
    reward_collision: float = C.REWARD_WEIGHTS["collision"]
    solver_iterations: int | None = None
    """The constraint solver's iterations per physics substep; None: the model's (3). Fewer
    shorten every step (under vmap the solver runs until its slowest env converges)."""
    line_search_iterations: int | None = None
    """The solver's line-search iterations; None: the model's (8)."""

    @property
    def reward_weights(self) -> dict[str, float]:
        """The four weights by reward-term name."""
        return {name: getattr(self, f"reward_{name}") for name in C.REWARD_WEIGHTS}

    def validate(self, prefix: str = "env.door") -> None:
        """Raises ValueError naming the first invalid field."""
        check_positive_int(f"{prefix}.max_steps", self.max_steps)
        if self.depth_resolution is not None:
            check_positive_int(f"{prefix}.depth_resolution", self.depth_resolution)
        for name in C.REWARD_WEIGHTS:
            check_finite(f"{prefix}.reward_{name}", getattr(self, f"reward_{name}"))
        for name in ("solver_iterations", "line_search_iterations"):
            if getattr(self, name) is not None:
                check_positive_int(f"{prefix}.{name}", getattr(self, name))
