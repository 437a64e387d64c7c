"""`PointEnv`: a point steered by velocity commands to a goal, both drawn at random."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from hrl4in_jax.envs.core import Box, Env, State
from hrl4in_jax.envs.goal_space import GoalSpace

LOW, HIGH = -1.0, 1.0  # the square, per axis
SUBGOAL_THRESHOLD = 0.05  # HAC's default box test of a subgoal, per axis


@struct.dataclass
class PointState:
    position: jax.Array  # [2]
    goal: jax.Array  # [2]
    step_count: jax.Array  # int32


class PointEnv(Env):
    """Start and goal uniform in the square; `position += speed · clip(action, -1, 1)`, kept in
    the square. Reward 1 on the step that comes within `goal_radius` of the goal (terminated),
    else 0; truncated after `max_steps`. Observations: `position` and `goal`, each `[2]`."""

    def __init__(self, max_steps: int = 100, speed: float = 0.1, goal_radius: float = 0.1):
        if max_steps < 1:
            raise ValueError(f"max_steps: expected a positive integer, got {max_steps}")
        self.max_steps = int(max_steps)
        self.speed = float(speed)
        self.goal_radius = float(goal_radius)

    @property
    def observation_spec(self) -> dict[str, Box]:
        box = Box((2,), jnp.float32, LOW, HIGH)
        return {"position": box, "goal": box}

    @property
    def action_spec(self) -> Box:
        return Box((2,), jnp.float32, -1.0, 1.0)

    @property
    def goal_space(self) -> GoalSpace:
        """The goal is the goal position; subgoals are positions in the square."""
        return GoalSpace(
            state=lambda obs: obs["position"],
            goal=lambda obs: obs["goal"],
            achieved_goal=lambda obs: obs["position"],
            goal_reached=self.reached,
            achieved_subgoal=lambda obs: obs["position"],
            subgoal_low=(LOW, LOW),
            subgoal_high=(HIGH, HIGH),
            subgoal_threshold=(SUBGOAL_THRESHOLD, SUBGOAL_THRESHOLD),
        )

    def reached(self, goal: jax.Array, position: jax.Array) -> jax.Array:
        """True where `position` is within `goal_radius` of `goal`.  # [..., 2] -> [...]"""
        return jnp.linalg.norm(position - goal, axis=-1) < self.goal_radius

    def reset(self, key: jax.Array) -> State:
        key, start_key, goal_key = jax.random.split(key, 3)
        start = jax.random.uniform(start_key, (2,), minval=LOW, maxval=HIGH)
        goal = jax.random.uniform(goal_key, (2,), minval=LOW, maxval=HIGH)
        s = PointState(position=start, goal=goal, step_count=jnp.zeros((), jnp.int32))
        false = jnp.zeros((), bool)
        return State(
            env_state=s,
            obs=self._observe(s),
            reward=jnp.zeros((), jnp.float32),
            terminated=false,
            truncated=false,
            metrics=self._metrics(s, false),
            info={"key": key},
        )

    def step(self, state: State, action: jax.Array) -> State:
        s = state.env_state
        move = self.speed * jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        position = jnp.clip(s.position + move, LOW, HIGH)
        s = PointState(position=position, goal=s.goal, step_count=s.step_count + 1)
        success = self.reached(s.goal, position)
        return state.replace(
            env_state=s,
            obs=self._observe(s),
            reward=success.astype(jnp.float32),
            terminated=success,
            truncated=~success & (s.step_count >= self.max_steps),
            metrics=self._metrics(s, success),
        )

    def _observe(self, s: PointState) -> dict[str, jax.Array]:
        return {"position": s.position, "goal": s.goal}

    def _metrics(self, s: PointState, success: jax.Array) -> dict[str, jax.Array]:
        return {"success": success, "goal_distance": jnp.linalg.norm(s.position - s.goal)}
