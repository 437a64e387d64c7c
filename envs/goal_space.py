"""An env's side of a goal-conditioned hierarchical learner (HAC): states, goals and subgoals.

HAC feeds the goal to every level as its own input and relabels it in hindsight, so the state
`state(obs)` must not contain the episode's goal. The top level's actions are absolute subgoals
in a box (`subgoal_low` … `subgoal_high`), judged by `achieved_subgoal(obs)`; the episode's end
goal `goal(obs)` is judged by `achieved_goal(obs)` with the env's own success test
`goal_reached`, so that the learner's success and the env's are the same event. Points are
arrays `[..., dim]` in the env's units; an env that serves HAC says so with a `goal_space`
property (the way `subgoal_space` serves HRL4IN).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import numpy as np

Obs = dict[str, jax.Array]


@dataclasses.dataclass(frozen=True)
class GoalSpace:
    """What HAC needs from an env; see the module docstring.

    `subgoal_threshold` is the default per-dimension box test of a subgoal: reached where
    `|achieved - subgoal| <= threshold` in every dimension (HAC's test).
    """

    state: Callable[[Obs], jax.Array]  # obs -> s [..., S], without the goal
    goal: Callable[[Obs], jax.Array]  # obs -> the episode's end goal [..., G]
    achieved_goal: Callable[[Obs], jax.Array]  # obs -> where the agent is in goal space
    goal_reached: Callable[[jax.Array, jax.Array], jax.Array]  # (goal, achieved) -> bool [...]
    achieved_subgoal: Callable[[Obs], jax.Array]  # obs -> where it is in subgoal space
    subgoal_low: tuple[float, ...]
    subgoal_high: tuple[float, ...]
    subgoal_threshold: tuple[float, ...]

    @property
    def subgoal_dim(self) -> int:
        return len(self.subgoal_low)

    def subgoal_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """`(low, high)` of the subgoal box as float32 arrays `[D]`."""
        return np.asarray(self.subgoal_low, np.float32), np.asarray(self.subgoal_high, np.float32)
