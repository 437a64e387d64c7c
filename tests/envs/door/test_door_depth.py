"""Ray-cast depth from the base camera against distances worked out by hand."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import observations, raycast


def test_depth_pixels_match_the_scene_geometry(door_env, door_reset_to):
    state = door_reset_to(jnp.float32(0.0), jax.random.PRNGKey(0))  # facing the door, +x
    d = state.env_state.data
    ids = door_env.ids
    fovy = float(door_env.model.cam_fovy[ids.camera])
    rays = observations.camera_rays(3, fovy).astype(np.float32)
    scene = raycast.StaticScene.from_model(door_env.model)
    depth = jax.jit(lambda data: observations.depth_image(scene, data, ids, rays, 3))(d)
    assert depth.shape == (3, 3, 1)
    assert np.all((np.asarray(depth) >= 0.0) & (np.asarray(depth) <= 1.0))
    cam = np.asarray(d.cam_xpos[ids.camera])
    door_face_x = door_env.model.body_pos[ids.door_body][0] - 0.02  # panel half-thickness
    assert float(depth[1, 1, 0]) == pytest.approx((door_face_x - cam[0]) / C.DEPTH_MAX_M, abs=1e-4)
    down = np.arctan(2.0 / 3.0 * np.tan(np.radians(fovy) / 2.0))  # bottom pixel centre's pitch
    floor = cam[2] / np.sin(down)
    assert float(depth[2, 1, 0]) == pytest.approx(floor / C.DEPTH_MAX_M, abs=1e-4)
    up_to_door = (door_face_x - cam[0]) / np.cos(down)  # top centre: the door, not the arm
    assert float(depth[0, 1, 0]) == pytest.approx(up_to_door / C.DEPTH_MAX_M, abs=1e-4)


def test_default_env_observes_a_16x16_depth_image_and_none_switches_it_off(door_env):
    from hrl4in_jax.envs.door import DoorEnv

    spec = DoorEnv(model=door_env.model).observation_spec
    assert C.DEFAULT_DEPTH_RESOLUTION == 16
    assert spec["depth"].shape == (16, 16, 1) and spec["state"].shape == (observations.STATE_SIZE,)
    assert set(door_env.observation_spec) == {"state"}  # depth_resolution=None
