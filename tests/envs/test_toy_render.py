"""The renderer draws the right things in the right places and writes a PNG, headless."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs.toy import ToyEnv, make_state, solver
from hrl4in_jax.envs.toy.render import render, subgoal_to_grid
from hrl4in_jax.envs.toy.rules import sensor


def _artists(fig, gid):
    ax = fig.axes[0]
    return [a for a in [*ax.patches, *ax.lines] if a.get_gid() == gid]


def test_state_picture_places_agent_goal_and_door(tmp_path):
    env = ToyEnv()
    state = env.reset_to(make_state(2, 3, 3, 7, 8, door=3), jax.random.key(0))
    png = tmp_path / "state.png"
    fig = render(state, title="start", path=png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 2000
    (agent,) = _artists(fig, "agent")
    assert agent.center == (3, 2)
    (heading,) = _artists(fig, "heading")
    tip = heading.get_xy()[np.argmax(heading.get_xy()[:, 1])]  # facing south: rows grow
    assert tip == pytest.approx((3, 2.47), abs=1e-6)
    (goal,) = _artists(fig, "goal")
    assert (goal.get_xdata()[0], goal.get_ydata()[0]) == (8, 7)
    (door,) = _artists(fig, "door")
    assert door.get_xy() == (4.5, 4.5)
    assert not _artists(fig, "trajectory") and not _artists(fig, "subgoal")


def test_trajectory_with_subgoals(tmp_path):
    env = ToyEnv()
    state = env.reset_to(make_state(3, 3, 0, 3, 6), jax.random.key(0))

    def body(state, _):
        state = env.step(state, solver.optimal_action(state.env_state))
        return state, state.env_state

    _, trajectory = jax.lax.scan(body, state, None, 13)
    subgoals = jnp.stack(
        [sensor(make_state(5, 4, 0, 0, 0, door=5)), sensor(make_state(3, 6, 1, 0, 0))]
    )
    fig = render(trajectory, subgoals=subgoals, path=tmp_path / "path.png")
    (line,) = _artists(fig, "trajectory")
    np.testing.assert_array_equal(line.get_xdata(), np.asarray(trajectory.col))
    assert (line.get_xdata()[-1], line.get_ydata()[-1]) == (6, 3)  # ends on the target
    assert len(_artists(fig, "subgoal")) == 2
    assert (tmp_path / "path.png").stat().st_size > 2000


def test_subgoal_to_grid_inverts_the_sensor():
    for row, col, o, door in [(5, 4, 0, 5), (1, 9, 2, 1), (9, 1, 3, 3)]:
        grid = subgoal_to_grid(np.asarray(sensor(make_state(row, col, o, 0, 0, door=door))))
        np.testing.assert_allclose(grid[[0, 1, 3]], [row, col, door], atol=1e-5)
        theta = grid[2]
        assert (np.cos(theta), np.sin(theta)) == pytest.approx(
            (np.cos(o * np.pi / 2), np.sin(o * np.pi / 2)), abs=1e-4
        )
