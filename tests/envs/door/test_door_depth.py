"""Ray-cast uint8 depth from the base camera against distances worked out by hand."""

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
    levels = jax.jit(lambda data: observations.depth_image(scene, data, ids, rays, 3))(d)
    assert levels.shape == (3, 3, 1) and levels.dtype == jnp.uint8
    depth_m = np.asarray(levels, np.float64) / C.DEPTH_LEVELS * C.DEPTH_MAX_M
    step_m = C.DEPTH_MAX_M / C.DEPTH_LEVELS  # one quantisation level
    cam = np.asarray(d.cam_xpos[ids.camera])
    door_face_x = door_env.model.body_pos[ids.door_body][0] - 0.02  # panel half-thickness
    assert depth_m[1, 1, 0] == pytest.approx(door_face_x - cam[0], abs=step_m)
    down = np.arctan(2.0 / 3.0 * np.tan(np.radians(fovy) / 2.0))  # bottom pixel centre's pitch
    assert depth_m[2, 1, 0] == pytest.approx(cam[2] / np.sin(down), abs=step_m)
    up_to_door = (door_face_x - cam[0]) / np.cos(down)  # top centre: the door, not the arm
    assert depth_m[0, 1, 0] == pytest.approx(up_to_door, abs=step_m)


def test_default_env_observes_a_16x16_depth_image_and_none_switches_it_off(door_env):
    from hrl4in_jax.envs.door import DoorEnv

    spec = DoorEnv(model=door_env.model).observation_spec
    assert C.DEFAULT_DEPTH_RESOLUTION == 16
    assert spec["depth"].shape == (16, 16, 1) and spec["state"].shape == (observations.STATE_SIZE,)
    depth = spec["depth"]
    assert (depth.dtype, depth.low, depth.high) == (jnp.uint8, 0, 255)
    assert set(door_env.observation_spec) == {"state"}  # depth_resolution=None
