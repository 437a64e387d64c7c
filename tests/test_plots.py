"""Figures render to files without a display, from real evaluation records and metrics logs."""

import json

import jax
import numpy as np
import pytest
from toy_solver_policy import solver_policy

from hrl4in_jax import plots
from hrl4in_jax.envs.toy import ToyEnv, make_state
from hrl4in_jax.envs.toy import entry as toy_entry
from hrl4in_jax.envs.toy import figures as toy_figures
from hrl4in_jax.envs.toy.subgoals import ENERGY_PER_PART, SELECTOR_NAMES
from hrl4in_jax.eval import run_episodes

PNG = b"\x89PNG"


def _gids(fig):
    return {a.get_gid() for ax in fig.axes for a in ax.get_children() if a.get_gid()}


@pytest.fixture(scope="module")
def solver_records():
    """Trajectory records of the BFS-optimal policy from three starts in the left room."""
    env = ToyEnv()
    starts = make_state(np.array([1, 9, 5]), np.array([1, 4, 2]), 0, np.array([9, 1, 5]), 9)
    first = jax.vmap(env.reset_to)(starts, jax.random.split(jax.random.PRNGKey(0), 3))
    run = lambda f: run_episodes(
        env,
        solver_policy(),
        (),
        f,
        jax.random.PRNGKey(1),
        max_steps=env.max_steps,
        energy_per_selector=ENERGY_PER_PART,
        pose=lambda s: toy_entry.pose(env, s),
    )
    return jax.device_get(jax.jit(run)(first))


def _write_metrics(path, steps, success_per_seed):
    lines = [
        json.dumps({"update": i + 1, "env_steps": s, "success": v, "episode_return": v})
        for i, (s, v) in enumerate(zip(steps, success_per_seed, strict=True))
    ]
    path.mkdir()
    (path / "metrics.jsonl").write_text("\n".join(lines) + "\n")


def test_learning_curves_compare_runs(tmp_path):
    _write_metrics(tmp_path / "a", [100, 200, 300], [[0.0, 0.1], [0.2, None], [0.5, 0.7]])
    _write_metrics(tmp_path / "b", [100, 200], [[0.1], [0.3]])
    steps, values = plots.seed_curves(tmp_path / "a", "success")
    np.testing.assert_array_equal(steps, [100, 200, 300])
    assert values.shape == (3, 2) and np.isnan(values[1, 1])
    path = tmp_path / "curves.png"
    fig = plots.learning_curves({"a": tmp_path / "a", "b": tmp_path / "b"}, path=path)
    assert path.read_bytes()[:4] == PNG
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 2


def test_selector_heatmap(solver_records, tmp_path):
    usage = toy_figures.selector_usage_by_cell(solver_records)
    path = tmp_path / "heat.png"
    fig = toy_figures.selector_heatmap(usage, SELECTOR_NAMES, path=path, title="solver")
    assert path.read_bytes()[:4] == PNG
    assert "usage" in _gids(fig) and len(fig.axes) == 4  # three panels and the colour bar
    visited = ~np.isnan(usage[2])
    assert visited.any() and np.all(usage[2][visited] == 1.0)  # the solver: whole body only


def test_toy_trajectory_and_phases(solver_records, tmp_path):
    path = tmp_path / "traj.png"
    fig = toy_figures.toy_trajectory(solver_records, 0, path=path)
    assert path.read_bytes()[:4] == PNG
    assert {"trajectory", "agent", "goal", "door"} <= _gids(fig)
    length = int(solver_records["length"][0])
    assert len(fig.axes[0].lines[0].get_xdata()) == length + 1
    fig = toy_figures.toy_trajectory_phases(
        solver_records, 1, SELECTOR_NAMES, path=tmp_path / "p.png"
    )
    assert len(fig.axes) == 1  # one selector all along: one phase


def test_selector_phases_split_where_the_selector_changes():
    selector = np.array([0, 0, 2, 2, 2, 0, 1, 0])
    assert toy_figures.selector_phases(selector, 3) == [(0, 2), (2, 5), (5, 8)]
    assert toy_figures.selector_phases(selector, 10) == [(0, 2), (2, 5), (5, 6), (6, 7), (7, 8)]


def test_selector_scatter(tmp_path):
    xy = np.random.default_rng(0).normal(size=(10, 20, 2))
    selector = np.tile(np.array([0, 1, -1, 1]), 50).reshape(10, 20)
    path = tmp_path / "scatter.png"
    fig = plots.selector_scatter(xy, selector, ("base-only", "base+arm"), path=path)
    assert path.read_bytes()[:4] == PNG
    offsets = [c.get_offsets().shape[0] for c in fig.axes[0].collections]
    assert offsets == [50, 100]
