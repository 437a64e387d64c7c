"""Offscreen rendering of stored door-env states, in a subprocess with an OpenGL backend.

The backend is fixed when mujoco is imported, so each try runs in a fresh interpreter (a
background job, `tests/background.py`). Skips (naming the backends tried) only where neither
EGL nor OSMesa is installed.
"""

import os
import sys
from pathlib import Path

import background
import pytest

SCRIPT = """
import mujoco, numpy as np
from hrl4in_jax import mjcf
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import video
model = mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))
qpos = np.tile(model.key_qpos[0], (2, 1))
qpos[1, 8] = 1.2  # door opened in the second frame
frames = video.render_frames(model, qpos, width=96, height=72)
assert len(frames) == 2 and frames[0].shape == (72, 96, 3)
assert frames[0].std() > 5.0 and np.abs(frames[0].astype(int) - frames[1]).max() > 50
print("rendered")
"""


@background.job
def rendering(folder: Path) -> list[str] | None:
    """Tries each backend in turn: None once one renders, else what each try said."""
    tried = []
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        run = background.run([sys.executable, "-c", SCRIPT], 120, env=env)
        if "rendered" in run.stdout:
            return None
        tried.append(f"{backend}: {run.stderr.strip().splitlines()[-1:]}")
    return tried


def test_renders_frames_offscreen():
    tried = rendering.result()
    if tried is None:
        return
    reason = f"no OpenGL backend for offscreen rendering ({'; '.join(tried)})"
    if os.environ.get("CI"):  # .ci/run installs OSMesa, so there it must render
        pytest.fail(reason)
    pytest.skip(reason)
