"""Offscreen video of a stored door-env rollout: `mujoco.Renderer` frames written to MP4.

Frames can show the current option's subgoal as a sphere coloured by its selector (the colours of
`figures`); `render_episode` does so for an episode of the evaluation records (`eval.episodes`).

Rendering needs an OpenGL backend chosen before mujoco is imported: `MUJOCO_GL=egl` (GPU or
Mesa EGL) or `MUJOCO_GL=osmesa` (CPU; Debian package libosmesa6). MP4 encoding needs an ffmpeg
binary, from PATH or from the imageio-ffmpeg wheel.

    MUJOCO_GL=osmesa python -m hrl4in_jax.envs.door.video --out door_expert.mp4 --yaw 1.0
"""

from __future__ import annotations

import argparse
import functools
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.colors import to_rgba

from hrl4in_jax.envs.door import figures

FPS = 10  # one frame per env step (0.1 s)
MARKER_RADIUS_M = 0.06


def rollout_qpos(env, expert, yaw: float, max_steps: int = 400, seed: int = 0) -> np.ndarray:
    """Joint positions `[T+1, nq]` of the expert's episode from a start yaw, for rendering."""
    import jax
    import jax.numpy as jnp

    from hrl4in_jax.envs import registry

    jit = functools.partial(registry.jit, "door")
    step, act = jit(env.step), jit(expert.__call__)
    state = jit(env.reset_to)(jnp.float32(yaw), jax.random.PRNGKey(seed))
    ex = expert.init()
    qpos = [np.asarray(state.env_state.data.qpos)]
    for _ in range(max_steps):
        action, ex = act(ex, state)
        state = step(state, action)
        qpos.append(np.asarray(state.env_state.data.qpos))
        if bool(state.done):
            break
    return np.stack(qpos)


def _add_marker(scene: mujoco.MjvScene, pos_m: np.ndarray, rgba, radius_m: float) -> None:
    """Appends a sphere to a scene filled by `update_scene` (drawn, not simulated)."""
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.array([radius_m, 0.0, 0.0]),
        np.asarray(pos_m, np.float64),
        np.eye(3).ravel(),
        np.asarray(rgba, np.float32),
    )
    scene.ngeom += 1


def render_frames(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    width: int = 480,
    height: int = 360,
    subgoals: np.ndarray | None = None,
    selectors: np.ndarray | None = None,
    marker_radius_m: float = MARKER_RADIUS_M,
) -> list[np.ndarray]:
    """RGB frames `[H, W, 3]` of each stored state, seen from above the start room.

    With `subgoals` `[T, 3]` (world frame, metres) and `selectors` `[T]`, frame t < T also shows
    the subgoal the agent pursues from state t, coloured by its selector (none where it is -1).
    """
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (-0.8, 0.0, 0.3)
    camera.distance, camera.azimuth, camera.elevation = 6.0, 30.0, -55.0
    marked = 0 if subgoals is None else len(subgoals)
    frames = []
    with mujoco.Renderer(model, height, width) as renderer:
        for t, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            if t < marked and selectors[t] >= 0:
                color = to_rgba(figures.SELECTOR_COLORS[int(selectors[t])])
                _add_marker(renderer.scene, subgoals[t], color, marker_radius_m)
            frames.append(renderer.render().copy())
    return frames


def episode_frames(
    records: Mapping[str, np.ndarray],
    episode: int,
    model: mujoco.MjModel | None = None,
    width: int = 480,
    height: int = 360,
    marker_radius_m: float = MARKER_RADIUS_M,
) -> list[np.ndarray]:
    """The frames of one episode of evaluation records (`traj/qpos`, `traj/subgoal`,
    `traj/selector`, `length`), each with its option's subgoal (see `render_frames`)."""
    ep = figures.episode_trajectory(records, episode)
    model = figures.world_model() if model is None else model
    return render_frames(
        model, ep["qpos"], width, height, ep["subgoal_m"], ep["selector"], marker_radius_m
    )


def ffmpeg_path() -> str:
    """An ffmpeg binary: the one on PATH, else the imageio-ffmpeg wheel's."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError as err:
        raise RuntimeError("MP4 needs ffmpeg on PATH or `pip install imageio-ffmpeg`") from err
    return imageio_ffmpeg.get_ffmpeg_exe()


def write_mp4(frames: Sequence[np.ndarray], path: str | Path, fps: int = FPS) -> Path:
    """Encodes frames to an H.264 MP4 with mediapy."""
    import mediapy

    mediapy.set_ffmpeg(ffmpeg_path())
    path = Path(path)
    mediapy.write_video(path, np.stack(frames), fps=fps)
    return path


def render_episode(
    records: Mapping[str, np.ndarray],
    episode: int,
    path: str | Path,
    model: mujoco.MjModel | None = None,
    width: int = 480,
    height: int = 360,
    fps: int = FPS,
) -> Path:
    """One episode of evaluation records as an MP4 with its subgoals (`episode_frames`)."""
    return write_mp4(episode_frames(records, episode, model, width, height), path, fps)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Render the scripted expert to MP4.")
    parser.add_argument("--out", default="door_expert.mp4")
    parser.add_argument("--yaw", type=float, default=1.0, help="start yaw (rad)")
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--frame", default=None, help="also save this step's frame as PNG")
    args = parser.parse_args(argv)

    from hrl4in_jax.envs.door import DoorEnv, ScriptedExpert

    env = DoorEnv(depth_resolution=None)  # the video renders the scene, not the depth
    qpos = rollout_qpos(env, ScriptedExpert(env), args.yaw)
    frames = render_frames(env.model, qpos, args.width, args.height)
    print(f"wrote {write_mp4(frames, args.out)} ({len(frames)} frames)")
    if args.frame is not None:
        import mediapy

        mediapy.write_image(args.frame, frames[min(len(frames) - 1, 110)])


if __name__ == "__main__":
    main()
