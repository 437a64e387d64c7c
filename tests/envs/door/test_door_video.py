"""Offscreen rendering of stored door-env states, in a subprocess with an OpenGL backend.

The backend is fixed when mujoco is imported, so each try runs in a fresh interpreter (a
background job, `tests/background.py`). Skips (naming the backends tried) only where neither
EGL nor OSMesa is installed; a backend that renders but fails a check fails the test.
"""

import os
import sys
from pathlib import Path

import background
import pytest

SCRIPT = """
import sys
import mujoco, numpy as np
from hrl4in_jax import mjcf
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import video
from hrl4in_jax.envs.door.interface import BASE_ARM, BASE_ONLY
model = mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))
qpos = np.tile(model.key_qpos[0], (2, 1))
qpos[1, 8] = 1.2  # door opened in the second frame
frames = video.render_frames(model, qpos, width=96, height=72)
print("backend ok", flush=True)
assert len(frames) == 2 and frames[0].shape == (72, 96, 3)
assert frames[0].std() > 5.0 and np.abs(frames[0].astype(int) - frames[1]).max() > 50

# a subgoal in view of three equal states: base-only, then base+arm, then none (-1)
still = np.tile(model.key_qpos[0], (3, 1))
subgoals = np.tile([-1.5, 1.0, 0.8], (3, 1))
selectors = np.array([BASE_ONLY, BASE_ARM, -1])
plain = video.render_frames(model, still, 96, 72)
marked = video.render_frames(model, still, 96, 72, subgoals, selectors, marker_radius_m=0.25)
changed = [np.abs(m.astype(int) - p).sum(-1) > 60 for m, p in zip(marked, plain)]
assert changed[0].sum() > 10 and changed[1].sum() > 10 and not changed[2].any()
blue, red = marked[0][changed[0]].mean(0), marked[1][changed[1]].mean(0)
assert blue[2] > blue[0] and red[0] > red[2], (blue, red)

# evaluation records: normalised subgoals, one per step, drawn in metres
records = {
    "traj/qpos": still[None],
    "traj/subgoal": subgoals[None, :2] / C.POSITION_SCALE_M,
    "traj/selector": selectors[None, :2],
    "length": np.array([2]),
}
from_records = video.episode_frames(records, 0, model, 96, 72, marker_radius_m=0.25)
assert all(np.array_equal(a, b) for a, b in zip(from_records, marked, strict=True))
assert video.render_episode(records, 0, sys.argv[1], model, 96, 72).stat().st_size > 0
print("rendered")
"""


@background.job
def rendering(folder: Path) -> list[str] | None:
    """Tries each backend in turn: None once one passes the checks, else what each try said;
    raises where a backend renders but a check fails."""
    tried = []
    for backend in ("egl", "osmesa"):
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        video = folder / f"{backend}.mp4"
        run = background.run([sys.executable, "-c", SCRIPT, str(video)], 120, env=env)
        if "rendered" in run.stdout:
            return None
        if "backend ok" in run.stdout:
            raise AssertionError(f"{backend} renders, but a check failed:\n{run.stderr}")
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
