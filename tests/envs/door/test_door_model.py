"""The MJCF files: they load in MuJoCo and MJX and keep the collision model cheap; the solver
settings a config may override."""

import mujoco
import numpy as np
import pytest
from mujoco import mjx

from hrl4in_jax import mjcf
from hrl4in_jax.envs import registry
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.envs.door.env import DoorEnv
from hrl4in_jax.envs.door.ids import DoorIds


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))


def test_robot_file_loads_alone_and_world_in_mjx(model):
    robot = mujoco.MjModel.from_xml_path(str(mjcf.path("door_robot.xml")))
    assert robot.nu == 8 and robot.njnt == 8
    mjx.put_model(model)
    assert model.nmat >= 1  # mjx.ray needs a material


def test_only_explicit_pairs_and_no_unsupported_geoms(model):
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)
    pair_geoms = np.concatenate([model.pair_geom1, model.pair_geom2])
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor not in pair_geoms  # no wheel-floor or support-floor contacts
    assert not np.any(model.geom_type[pair_geoms] == mujoco.mjtGeom.mjGEOM_CYLINDER)
    assert np.allclose(model.pair_friction[:, :2], 1.0)
    assert np.allclose(model.pair_friction[:, 2:], 0.0) and np.all(model.pair_dim == 3)


def test_regression_gripper_sank_into_the_door_panel(model):
    """Only the wrist and forearm collided, so the gripper and its ee site went ~4 cm into the
    closed door when the arm reached through it; the hand capsule now stops them at its face.

    CPU MuJoCo: the base 0.6 m in front of the door, the arm driven towards pointing straight
    ahead (through the panel) for 3 s.
    """
    ids = DoorIds.resolve(model)
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, ids.home_key)
    face_x = model.body_pos[ids.door_body][0] - model.geom(C.DOOR_GEOM).size[0]
    d.qpos[ids.base_qpos] = (face_x - 0.6, 0.35, 0.0)
    reach = np.array([0.0, -0.6, 0.0, 0.0, 0.0])
    deepest = -np.inf
    for _ in range(120):
        command = np.clip(3.0 * (reach - d.qpos[ids.arm_qpos]), -1.0, 1.0)
        d.ctrl[ids.arm_act] = command * np.asarray(C.ARM_MAX_RAD_S)
        mujoco.mj_step(model, d)
        deepest = max(deepest, d.site_xpos[ids.ee_site][0] - face_x)
    hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hand_collision")
    assert any({c.geom1, c.geom2} == {hand, ids.door_geom} for c in d.contact[: d.ncon])
    assert deepest < 0.005, deepest  # was 0.038


def test_door_range_timestep_and_equalities(model):
    ids = DoorIds.resolve(model)
    hinge = model.joint(C.DOOR_JOINT)
    assert np.allclose(hinge.range, [0.0, C.DOOR_MAX_RAD])
    assert 0 < hinge.damping[0] <= 10.0
    assert model.eq_active0[ids.latch_eq] and not model.eq_active0[ids.grasp_eq]
    assert model.eq_type[ids.grasp_eq] == mujoco.mjtEq.mjEQ_CONNECT
    assert np.isclose(C.CONTROL_DT_S / model.opt.timestep, 4.0)


def test_missing_name_is_a_clear_error(model):
    spec = mujoco.MjSpec.from_file(str(mjcf.path(C.WORLD_XML)))
    spec.delete(spec.camera(C.DEPTH_CAMERA))
    with pytest.raises(ValueError, match="camera 'depth_camera'"):
        DoorIds.resolve(spec.compile())


def test_solver_iterations_reach_both_models_and_leave_a_given_model_alone(model):
    before = (model.opt.iterations, model.opt.ls_iterations)
    options = DoorConfig(depth_resolution=None, solver_iterations=3, line_search_iterations=4)
    env = registry.make("door", options).unwrapped
    assert (env.model.opt.iterations, env.model.opt.ls_iterations) == (3, 4)
    assert (env.mjx_model.opt.iterations, env.mjx_model.opt.ls_iterations) == (3, 4)
    only_solver = DoorEnv(depth_resolution=None, model=model, solver_iterations=2)
    assert (only_solver.model.opt.iterations, only_solver.model.opt.ls_iterations) == (2, 8)
    assert (model.opt.iterations, model.opt.ls_iterations) == before == (3, 8)
