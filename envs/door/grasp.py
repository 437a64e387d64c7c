"""The grasp primitive and the door latch, as switches of the model's equality constraints.

`grasp` is a connect between the end-effector site and the handle site; `latch` holds the door
hinge at 0. Both live in `mjx.Data.eq_active`, so toggling them inside jit needs no new model.
A connect pulls from any distance, hence the 0.1 m gate on attaching.
"""

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.ids import DoorIds


def update(ids: DoorIds, eq_active: jax.Array, ee_xyz, handle_xyz, door_angle) -> jax.Array:
    """The equality switches for the next step.

    Attach when not grasping, the door is not yet open and the end-effector is within 0.1 m of
    the handle; the first attach releases the latch for good. Release when the door is open.
    """
    grasped = eq_active[ids.grasp_eq]
    is_open = jnp.asarray(door_angle) > C.DOOR_OPEN_RAD
    near = jnp.linalg.norm(ee_xyz - handle_xyz) < C.GRASP_RADIUS_M
    attach = ~grasped & ~is_open & near
    grasp_next = (grasped | attach) & ~is_open
    latch_next = eq_active[ids.latch_eq] & ~attach
    return eq_active.at[ids.grasp_eq].set(grasp_next).at[ids.latch_eq].set(latch_next)
