"""The door env's evaluation figures: the selector scatter and the four-phase episode figure.

Both draw on a top-down layout read from the MJCF (walls, door panel, hinge) and the task
constants (start, goal, success radius), from the records of `eval.episodes.run_episodes` with a
trajectory kept: `traj/qpos` `[N, T + 1, nq]`, `traj/phase` `[N, T + 1]`, `traj/selector`,
`traj/decision` `[N, T]`, `traj/subgoal` `[N, T, 3]` (normalised), `length` `[N]`. Figures are
`matplotlib.figure.Figure`s built without pyplot, returned and saved to `path` when given; the
scatter draws on `envs.figure_style.selector_scatter`. Artists carry a `gid` ("wall", "door",
"doorway", "hinge", "start", "goal", "path", "subgoal", "base") for notebooks and tests.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon, Rectangle

from hrl4in_jax import mjcf
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.ids import DoorIds
from hrl4in_jax.envs.door.interface import SUBGOAL_SPACE
from hrl4in_jax.envs.door.rewards import PHASE_OPEN, PHASE_REACH
from hrl4in_jax.envs.figure_style import SELECTOR_COLORS as STYLE_COLORS
from hrl4in_jax.envs.figure_style import save
from hrl4in_jax.envs.figure_style import selector_scatter as scatter

SELECTOR_NAMES = dict(enumerate(SUBGOAL_SPACE.selector_names))  # {BASE_ONLY: "base-only", ...}
SELECTOR_COLORS = {e: STYLE_COLORS[e] for e in SELECTOR_NAMES}
PANEL_TITLES = ("approach the door", "grasp and pull it open", "pass the doorway", "reach the goal")
WALL_COLOR, FLOOR_COLOR, DOOR_COLOR, GOAL_COLOR = "#4a4a4a", "#f7f7f2", "#8c5a33", "#2a9d3a"
EARLIER_ALPHA = 0.3  # the path of earlier panels, drawn under the panel's own


@functools.cache
def world_model() -> mujoco.MjModel:
    """The door world's CPU model, loaded once."""
    return mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))


def episode_trajectory(records: Mapping[str, np.ndarray], episode: int) -> dict[str, np.ndarray]:
    """One episode's `traj/*` fields cut to its length L (states `[L + 1]`, steps `[L]`), plus
    `subgoal_m` `[L, 3]`: the options' absolute subgoals in metres (world frame)."""
    length = int(records["length"][episode])
    steps = np.asarray(records["traj/selector"]).shape[1]
    out = {}
    for key, value in records.items():
        if key.startswith("traj/"):
            x = np.asarray(value[episode])
            out[key.removeprefix("traj/")] = x[: length + 1 if len(x) > steps else length]
    out["subgoal_m"] = out["subgoal"] * C.POSITION_SCALE_M
    return out


def _box_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """The xy corners `[4, 2]` of a box geom seen from above (its top-down footprint)."""
    half = model.geom_size[geom, :2]
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    axes = data.geom_xmat[geom].reshape(3, 3)[:2, :2]  # columns: the box's x, y axes
    return data.geom_xpos[geom, :2] + (signs * half) @ axes.T


def _posed(model: mujoco.MjModel, ids: DoorIds, door_angle_rad: float) -> mujoco.MjData:
    """The home keyframe with the door hinge at `door_angle_rad`, positions computed."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, ids.home_key)
    data.qpos[ids.door_qpos] = door_angle_rad
    mujoco.mj_kinematics(model, data)
    return data


def draw_layout(ax: Axes, door_angle_rad: float = 0.0, model: mujoco.MjModel | None = None) -> Axes:
    """The two rooms top-down: floor, walls (the world body's boxes in the static geom group),
    the doorway (the closed panel's outline, dashed), the door panel at `door_angle_rad` and its
    hinge, the start position (its yaw is random) and the goal with its success radius."""
    model = world_model() if model is None else model
    ids = DoorIds.resolve(model)
    data, closed = _posed(model, ids, door_angle_rad), _posed(model, ids, 0.0)
    static = (model.geom_group == C.STATIC_GEOM_GROUP) & (model.geom_bodyid == 0)
    walls = np.flatnonzero(static & (model.geom_type == mujoco.mjtGeom.mjGEOM_BOX))
    corners = np.concatenate([_box_corners(model, data, g) for g in walls])
    for plane in np.flatnonzero(static & (model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)):
        (x, y), (hx, hy) = data.geom_xpos[plane, :2], model.geom_size[plane, :2]
        ax.add_patch(Rectangle((x - hx, y - hy), 2 * hx, 2 * hy, fc=FLOOR_COLOR, zorder=0))
    for g in walls:
        ax.add_patch(Polygon(_box_corners(model, data, g), fc=WALL_COLOR, zorder=0, gid="wall"))
    doorway = _box_corners(model, closed, ids.door_geom)
    ax.add_patch(Polygon(doorway, fill=False, ec=DOOR_COLOR, ls="--", lw=0.8, gid="doorway"))
    door = _box_corners(model, data, ids.door_geom)
    ax.add_patch(Polygon(door, fc=DOOR_COLOR, ec=DOOR_COLOR, lw=2, zorder=0.5, gid="door"))
    ax.plot(*data.xpos[ids.door_body, :2], "o", color="k", ms=3, gid="hinge")
    ax.plot(*C.START_XY, "^", color="k", mfc="none", ms=7, gid="start")
    ax.add_patch(
        Circle(C.GOAL_XY, C.SUCCESS_RADIUS_M, fc=GOAL_COLOR, alpha=0.3, zorder=0.5, gid="goal")
    )
    ax.plot(*C.GOAL_XY, "*", color=GOAL_COLOR, mec="k", ms=10)
    margin = 0.1
    ax.set_xlim(corners[:, 0].min() - margin, corners[:, 0].max() + margin)
    ax.set_ylim(corners[:, 1].min() - margin, corners[:, 1].max() + margin)
    ax.set_aspect("equal")
    return ax


def selector_scatter(
    records: Mapping[str, np.ndarray],
    path: str | Path | None = None,
    model: mujoco.MjModel | None = None,
) -> Figure:
    """The base's xy at every live step of every episode, coloured by the selector it chose
    there, on the layout; the legend gives each selector's share of the steps."""
    model = world_model() if model is None else model
    base_xy = DoorIds.resolve(model).base_qpos[:2]
    selector = np.asarray(records["traj/selector"])  # [N, T]
    xy = np.asarray(records["traj/qpos"])[:, :-1][..., base_xy]  # [N, T, 2], acting from there
    steps = int(np.sum(selector >= 0))
    names = [
        f"{name} ({np.sum(selector == e) / max(steps, 1):.0%})"
        for e, name in SELECTOR_NAMES.items()
    ]
    successes = int(np.sum(records["success"]))
    title = f"{len(selector)} episodes ({successes} successes), {steps} steps"
    fig = scatter(xy, selector, names, title=title)
    fig.set_size_inches(6.5, 4.6)
    draw_layout(fig.axes[0], model=model)
    return save(fig, path)


def phase_panels(phase: np.ndarray, base_x: np.ndarray) -> np.ndarray:
    """The panel `[L]` of each step, from the state it starts in (`phase`, `base_x` `[L]`):
    0 phase 1, 1 phase 2, 2 phase 3 in the start room, 3 phase 3 in the goal room (past the
    doorway's x, as the reward's goal distance has it). Never decreases: a base that backs into
    the start room after reaching the goal room stays in the last panel."""
    in_start_room = base_x < C.DOORWAY_XY[0]
    panel = np.select([phase == PHASE_REACH, phase == PHASE_OPEN, in_start_room], [0, 1, 2], 3)
    return np.maximum.accumulate(panel)


def phase_trajectory(
    records: Mapping[str, np.ndarray],
    episode: int = 0,
    path: str | Path | None = None,
    model: mujoco.MjModel | None = None,
) -> Figure:
    """One episode in four panels (`PANEL_TITLES`, split by `phase_panels`): each shows the base
    path so far coloured by selector (earlier panels' part faded), the xy of the subgoals of the
    options started in the panel, the base and the door at the panel's last state."""
    model = world_model() if model is None else model
    ids = DoorIds.resolve(model)
    ep = episode_trajectory(records, episode)
    base_xy = ep["qpos"][:, ids.base_qpos[:2]]  # [L + 1, 2]
    panel = phase_panels(ep["phase"][:-1], base_xy[:-1, 0])
    colors = np.array([to_rgba(SELECTOR_COLORS[e]) for e in ep["selector"]]).reshape(-1, 4)
    segments = np.stack([base_xy[:-1], base_xy[1:]], axis=1)  # [L, 2, 2]
    fig = Figure(figsize=(13, 3.4), layout="constrained")
    for k, (ax, title) in enumerate(zip(fig.subplots(1, 4), PANEL_TITLES, strict=True)):
        steps = np.flatnonzero(panel == k)
        if not steps.size:
            draw_layout(ax, model=model)
            ax.set_title(f"{k + 1}. {title}: not reached", fontsize=9)
            continue
        lo, hi = int(steps[0]), int(steps[-1]) + 1
        door_rad = float(ep["qpos"][hi, ids.door_qpos])
        draw_layout(ax, door_rad, model)
        faded = colors[:hi].copy()
        faded[:lo, 3] = EARLIER_ALPHA
        ax.add_collection(LineCollection(segments[:hi], colors=faded, lw=2, gid="path"))
        decided = steps[ep["decision"][steps]]
        ax.scatter(
            *ep["subgoal_m"][decided, :2].T,
            c=colors[decided],
            marker="X",
            s=40,
            ec="k",
            lw=0.5,
            zorder=3,
            gid="subgoal",
        )
        ax.plot(*base_xy[hi], "o", color="k", ms=5, zorder=3, gid="base")
        ax.set_title(
            f"{k + 1}. {title}\nsteps {lo}–{hi}, door {np.degrees(door_rad):.0f}°", fontsize=9
        )
    handles = [
        Line2D([], [], color=c, lw=2, label=SELECTOR_NAMES[e]) for e, c in SELECTOR_COLORS.items()
    ]
    handles.append(Line2D([], [], color="w", marker="X", mec="k", ms=7, label="subgoal (xy)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8)
    outcome = "success" if records["success"][episode] else "failure"
    fig.suptitle(f"episode {episode}: {len(ep['selector'])} steps, {outcome}", fontsize=10)
    return save(fig, path)
