"""The fused depth ray caster against `mjx.ray` (the general one) on the same rays and scenes."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from hrl4in_jax import mjcf
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import observations, raycast

GROUP = tuple(int(g == C.STATIC_GEOM_GROUP) for g in range(6))


def scenes(env, reset_to):
    """Start poses at four yaws, and the base beside the door swung open by 0.9 rad."""
    ids = env.ids
    for yaw in (0.0, 1.0, 2.5, -2.0):
        yield reset_to(jnp.float32(yaw), jax.random.PRNGKey(0)).env_state.data
    d = mujoco.MjData(env.model)  # posed by CPU MuJoCo: eager MJX kinematics compiles slowly
    mujoco.mj_resetDataKeyframe(env.model, d, ids.home_key)
    d.qpos[ids.door_qpos] = 0.9
    d.qpos[ids.base_qpos] = (-0.9, 0.4, 0.3)
    mujoco.mj_kinematics(env.model, d)
    mujoco.mj_camlight(env.model, d)
    yield mjx.put_data(env.model, d)


def test_fused_rays_equal_mjx_ray_on_every_pixel(door_env, door_reset_to):
    ids, m = door_env.ids, door_env.mjx_model
    scene = raycast.StaticScene.from_model(door_env.model)
    fovy = float(door_env.model.cam_fovy[ids.camera])
    rays = observations.camera_rays(24, fovy).astype(np.float32)

    @jax.jit
    def both(d):
        origin = d.cam_xpos[ids.camera]
        dirs = rays @ d.cam_xmat[ids.camera].T
        ours = raycast.ray_distances(scene, d.geom_xpos, d.geom_xmat, origin, dirs)
        ref, _ = jax.vmap(lambda v: mjx.ray(m, d, origin, v, geomgroup=GROUP))(dirs)
        return ours, ref

    for d in scenes(door_env, door_reset_to):
        ours, ref = map(np.asarray, both(d))
        np.testing.assert_array_equal(ours < 0, ref < 0)  # the same misses (-1)
        np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-5)
        assert (ref > 0).mean() > 0.5  # the rays mostly hit something


def test_a_static_geom_of_another_type_is_refused():
    model = mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall_north")
    model.geom_type[wall] = mujoco.mjtGeom.mjGEOM_SPHERE
    with pytest.raises(ValueError, match="geom 'wall_north' is mjGEOM_SPHERE"):
        raycast.StaticScene.from_model(model)
