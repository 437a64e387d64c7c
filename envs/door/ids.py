"""Model indices of the door env's named parts, resolved once from the names in `constants`."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from hrl4in_jax.envs.door import constants as C


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ValueError(f"MJCF: expected a {obj.name.removeprefix('mjOBJ_').lower()} {name!r}")
    return int(i)


@dataclasses.dataclass(frozen=True)
class DoorIds:
    """qpos/qvel addresses, actuator, body, site, equality, camera and geom ids."""

    base_qpos: np.ndarray  # [3] x, y, yaw
    base_qvel: np.ndarray  # [3]
    arm_qpos: np.ndarray  # [5]
    arm_qvel: np.ndarray  # [5]
    door_qpos: int
    door_qvel: int
    base_act: np.ndarray  # [3]
    arm_act: np.ndarray  # [5]
    base_body: int
    door_body: int
    ee_site: int
    handle_site: int
    latch_eq: int
    grasp_eq: int
    camera: int
    grasp_geoms: np.ndarray  # arm geoms allowed to touch the door while grasping
    door_geom: int
    home_key: int

    @classmethod
    def resolve(cls, model: mujoco.MjModel) -> DoorIds:
        joint = mujoco.mjtObj.mjOBJ_JOINT

        def qpos(names):
            return np.array([model.jnt_qposadr[_id(model, joint, n)] for n in names])

        def qvel(names):
            return np.array([model.jnt_dofadr[_id(model, joint, n)] for n in names])

        def many(obj, names):
            return np.array([_id(model, obj, n) for n in names])

        act = mujoco.mjtObj.mjOBJ_ACTUATOR
        ids = cls(
            base_qpos=qpos(C.BASE_JOINTS),
            base_qvel=qvel(C.BASE_JOINTS),
            arm_qpos=qpos(C.ARM_JOINTS),
            arm_qvel=qvel(C.ARM_JOINTS),
            door_qpos=int(qpos([C.DOOR_JOINT])[0]),
            door_qvel=int(qvel([C.DOOR_JOINT])[0]),
            base_act=many(act, C.BASE_ACTUATORS),
            arm_act=many(act, C.ARM_ACTUATORS),
            base_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, C.BASE_BODY),
            door_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, C.DOOR_BODY),
            ee_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, C.EE_SITE),
            handle_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, C.HANDLE_SITE),
            latch_eq=_id(model, mujoco.mjtObj.mjOBJ_EQUALITY, C.LATCH_EQ),
            grasp_eq=_id(model, mujoco.mjtObj.mjOBJ_EQUALITY, C.GRASP_EQ),
            camera=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, C.DEPTH_CAMERA),
            grasp_geoms=many(mujoco.mjtObj.mjOBJ_GEOM, C.GRASP_GEOMS),
            door_geom=_id(model, mujoco.mjtObj.mjOBJ_GEOM, C.DOOR_GEOM),
            home_key=_id(model, mujoco.mjtObj.mjOBJ_KEY, C.HOME_KEY),
        )
        if model.nu != len(C.BASE_ACTUATORS) + len(C.ARM_ACTUATORS):
            raise ValueError(f"MJCF: expected 8 actuators (3 base servos + 5 arm), got {model.nu}")
        return ids
