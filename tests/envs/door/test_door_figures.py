"""The door env's evaluation figures, on hand-made trajectory records (CPU MuJoCo model only)."""

import mujoco
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from hrl4in_jax import mjcf
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import figures
from hrl4in_jax.envs.door.ids import DoorIds
from hrl4in_jax.envs.door.interface import BASE_ARM, BASE_ONLY

MAX_STEPS = 12
LENGTHS = (10, 6)
# Episode 0 per state: phase 1 for 3 steps, 2 for 3 (the door opens from state 3), then 3; the
# base drives straight along y = 0 from the start through the doorway (x = 0 between states 7
# and 8).
PHASE = (1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3)
BASE_X = C.START_XY[0] + np.arange(LENGTHS[0] + 1) / 3
DECISIONS = (0, 3, 6, 8)  # options start here; episode 0's panels are steps 0-2, 3-5, 6-7, 8-9


@pytest.fixture(scope="module")
def model():
    return figures.world_model()


@pytest.fixture(scope="module")
def records(model):
    """Two episodes of `run_episodes` records with a trajectory; episode 1 a shorter copy."""
    ids = DoorIds.resolve(model)
    n, t = len(LENGTHS), MAX_STEPS
    qpos = np.tile(model.key_qpos[ids.home_key], (n, t + 1, 1))
    qpos[:, : len(BASE_X), ids.base_qpos[0]] = BASE_X
    qpos[:, len(BASE_X) :, ids.base_qpos[0]] = BASE_X[-1]
    qpos[:, 3:, ids.door_qpos] = np.minimum(np.arange(t - 2) * 0.6, C.DOOR_MAX_RAD)
    phase = np.full((n, t + 1), PHASE[-1])
    phase[:, : len(PHASE)] = PHASE
    selector = np.full((n, t), -1)
    decision = np.zeros((n, t), bool)
    for i, length in enumerate(LENGTHS):
        steps = np.arange(length)
        selector[i, :length] = np.where(phase[i, :length] == 2, BASE_ARM, BASE_ONLY)
        decision[i, :length] = np.isin(steps, DECISIONS)
    subgoal = np.zeros((n, t, 3))
    subgoal[..., 0] = (qpos[:, 1:, ids.base_qpos[0]] + 0.5) / C.POSITION_SCALE_M
    subgoal[..., 2] = 0.8 / C.POSITION_SCALE_M
    return {
        "traj/qpos": qpos,
        "traj/phase": phase,
        "traj/selector": selector,
        "traj/subgoal": subgoal,
        "traj/decision": decision,
        "length": np.array(LENGTHS),
        "success": np.array([True, False]),
    }


def test_episode_trajectory_cuts_to_length_and_converts_subgoals_to_metres(records):
    ep = figures.episode_trajectory(records, 1)
    assert ep["qpos"].shape[0] == ep["phase"].shape[0] == LENGTHS[1] + 1
    assert ep["selector"].shape == ep["decision"].shape == (LENGTHS[1],)
    np.testing.assert_allclose(ep["subgoal_m"], ep["subgoal"] * C.POSITION_SCALE_M)
    assert np.all(ep["selector"] >= 0)


def test_layout_walls_come_from_the_model(model):
    spec = mujoco.MjSpec.from_file(str(mjcf.path(C.WORLD_XML)))
    spec.geom("wall_east").pos[0] = 3.0
    moved = spec.compile()
    for m in (model, moved):
        fig = Figure()
        ax = figures.draw_layout(fig.add_subplot(), model=m)
        walls = [p for p in ax.patches if p.get_gid() == "wall"]
        static = (m.geom_group == C.STATIC_GEOM_GROUP) & (m.geom_bodyid == 0)
        assert len(walls) == np.sum(static & (m.geom_type == mujoco.mjtGeom.mjGEOM_BOX))
        east = m.geom("wall_east")  # its outline is one of the walls drawn
        outline = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * east.size[:2] + east.pos[:2]
        assert sum(np.allclose(p.get_xy()[:4], outline) for p in walls) == 1
    assert len([p for p in ax.patches if p.get_gid() == "door"]) == 1
    (goal,) = [p for p in ax.patches if p.get_gid() == "goal"]
    assert goal.center == C.GOAL_XY and goal.radius == C.SUCCESS_RADIUS_M


def test_open_door_swings_towards_the_start_room(model):
    panels = {}
    for angle in (0.0, C.DOOR_OPEN_RAD):
        ax = figures.draw_layout(Figure().add_subplot(), angle, model)
        (door,) = [p for p in ax.patches if p.get_gid() == "door"]
        panels[angle] = door.get_xy()
    assert panels[0.0][:, 0].max() > C.DOORWAY_XY[0] - 0.2  # closed: in the wall's gap
    assert panels[C.DOOR_OPEN_RAD][:, 0].min() < C.DOORWAY_XY[0] - 0.8  # open: into the room


def test_scatter_has_one_point_per_live_step_in_its_selectors_colour(records, tmp_path):
    fig = figures.selector_scatter(records, tmp_path / "scatter.png")
    assert (tmp_path / "scatter.png").stat().st_size > 0
    ax = fig.axes[0]
    selector = records["traj/selector"]
    points = 0
    for e, color in figures.SELECTOR_COLORS.items():
        (dots,) = [c for c in ax.collections if c.get_gid() == f"selector{e}"]
        xy = dots.get_offsets()
        assert len(xy) == np.sum(selector == e)
        np.testing.assert_allclose(dots.get_facecolor()[0], to_rgba(color))
        points += len(xy)
    assert points == sum(LENGTHS)
    base_only = np.sum(selector == BASE_ONLY) / sum(LENGTHS)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[BASE_ONLY] == f"base-only ({base_only:.0%})"
    assert any(p.get_gid() == "wall" for p in ax.patches)


def test_phase_panels_split_where_phase_and_doorway_say():
    panel = figures.phase_panels(np.array(PHASE[:-1]), BASE_X[:-1])
    np.testing.assert_array_equal(panel, [0, 0, 0, 1, 1, 1, 2, 2, 3, 3])
    back_into_the_start_room = figures.phase_panels(np.array([3, 3, 3]), np.array([-1, 1, -1]))
    np.testing.assert_array_equal(back_into_the_start_room, [2, 3, 3])


def test_phase_figure_shows_each_panels_path_subgoals_and_door(records, model, tmp_path):
    fig = figures.phase_trajectory(records, 0, tmp_path / "phases.png")
    assert (tmp_path / "phases.png").stat().st_size > 0
    door_qpos = DoorIds.resolve(model).door_qpos
    ends = (3, 6, 8, 10)
    for ax, end, decided in zip(fig.axes, ends, ([0], [3], [6], [8]), strict=True):
        (path,) = [c for c in ax.collections if c.get_gid() == "path"]
        assert len(path.get_segments()) == end  # the path from the start to the panel's end
        (subgoals,) = [c for c in ax.collections if c.get_gid() == "subgoal"]
        expected = records["traj/subgoal"][0, decided, :2] * C.POSITION_SCALE_M
        np.testing.assert_allclose(subgoals.get_offsets(), expected)
        door_deg = np.degrees(records["traj/qpos"][0, end, door_qpos])
        assert f"door {door_deg:.0f}°" in ax.get_title()
    (path,) = [c for c in fig.axes[1].collections if c.get_gid() == "path"]
    colors = path.get_colors()
    np.testing.assert_allclose(colors[3], to_rgba(figures.SELECTOR_COLORS[BASE_ARM]))
    assert colors[0][3] == figures.EARLIER_ALPHA  # earlier panels' path faded


def test_phase_figure_marks_panels_an_episode_never_reached(records):
    fig = figures.phase_trajectory(records, 1)  # 6 steps: phases 1 and 2 only
    assert [ax.get_title().endswith("not reached") for ax in fig.axes] == [False, False, True, True]


def test_the_trajectory_pose_of_a_batch_is_each_envs_own(model):
    """`pose` (what the evaluator records) reads per env: a batch's grasp flags, not a row."""
    from types import SimpleNamespace

    from hrl4in_jax.envs.door.entry import pose

    ids = DoorIds.resolve(model)
    n = 3
    eq_active = np.zeros((n, model.neq), bool)
    eq_active[1, ids.grasp_eq] = True
    data = SimpleNamespace(qpos=np.zeros((n, model.nq)), eq_active=eq_active)
    env = SimpleNamespace(unwrapped=SimpleNamespace(ids=ids))
    got = pose(env, SimpleNamespace(data=data, phase=np.ones(n, np.int32)))
    assert got["grasped"].tolist() == [False, True, False]
    assert got["qpos"].shape == (n, model.nq) and got["phase"].shape == (n,)
