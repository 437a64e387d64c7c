"""What HAC needs from the door env: the goal-free state, the goal and the subgoal box.

In the state vector's normalised units (metres / `POSITION_SCALE_M`). The state is the vector
without its goal block (HAC relabels goals; the depth image is not used); the end goal is the
base's xy, reached as the env's success test has it (within `SUCCESS_RADIUS_M`), so HAC's
success and the env's are the same event; subgoals are absolute end-effector positions in the
room's box, each axis judged within `SUBGOAL_TOLERANCE_M` (HRL4IN's 0.05 m).
"""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.interface import achieved
from hrl4in_jax.envs.door.observations import STATE_SIZE, STATE_SLICES
from hrl4in_jax.envs.goal_space import GoalSpace

_GOAL = STATE_SLICES["goal_xy"]
STATE_COLUMNS = np.array([i for i in range(STATE_SIZE) if not _GOAL.start <= i < _GOAL.stop])
SUCCESS_RADIUS = C.SUCCESS_RADIUS_M / C.POSITION_SCALE_M


def state(obs: dict[str, jax.Array]) -> jax.Array:
    """The state vector without the goal.  # [..., STATE_SIZE - 2]"""
    return obs["state"][..., STATE_COLUMNS]


def goal(obs: dict[str, jax.Array]) -> jax.Array:
    return obs["state"][..., _GOAL]


def base_xy(obs: dict[str, jax.Array]) -> jax.Array:
    return obs["state"][..., STATE_SLICES["base_xy"]]


def goal_reached(goal_xy: jax.Array, xy: jax.Array) -> jax.Array:
    """The env's success test on normalised positions.  # [...]"""
    return jnp.linalg.norm(xy - goal_xy, axis=-1) < SUCCESS_RADIUS


_BOX_M = np.array([C.ROOM_X_M, C.ROOM_Y_M, C.EE_Z_M]) / C.POSITION_SCALE_M  # [3, (low, high)]

GOAL_SPACE = GoalSpace(
    state=state,
    goal=goal,
    achieved_goal=base_xy,
    goal_reached=goal_reached,
    achieved_subgoal=achieved,
    subgoal_low=tuple(_BOX_M[:, 0].tolist()),
    subgoal_high=tuple(_BOX_M[:, 1].tolist()),
    subgoal_threshold=(C.SUBGOAL_TOLERANCE_M / C.POSITION_SCALE_M,) * 3,
)
