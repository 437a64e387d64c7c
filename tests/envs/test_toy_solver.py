"""The exact solver: the spec's optimum, an independent BFS, and following its table in jit."""

import time

import jax
import jax.numpy as jnp
import numpy as np
import toy_rules_model as model

from hrl4in_jax.envs.toy import ToyEnv, all_starts, make_state, solver
from hrl4in_jax.envs.toy.starts import start_table


def _follow_policy(env: ToyEnv, start, horizon: int):
    """Steps the solver's action from a batch of starts; the first success step per env (1-based,
    0 if none) and the energy spent until then.  # [N], [N]"""

    def episode(s):
        def body(carry, _):
            state, first, energy = carry
            running = first == 0
            state = env.step(state, solver.optimal_action(state.env_state))
            energy = energy + jnp.where(running, state.metrics["energy"], 0)
            first = jnp.where(running & state.terminated, state.env_state.step_count, first)
            return (state, first, energy), None

        state = env.reset_to(s, jax.random.key(0))
        return jax.lax.scan(body, (state, jnp.int32(0), jnp.int32(0)), None, horizon)[0][1:]

    return jax.jit(jax.vmap(episode))(start)


def test_optimum_over_the_5184_starts_matches_the_spec():
    steps = solver.optimal_steps_per_start()
    assert steps.shape == (5184,)
    assert round(float(steps.mean()), 3) == 15.229 and round(float(steps.mean() - 1), 3) == 14.229
    assert steps.min() == 6 and steps.max() == 23
    np.testing.assert_array_equal(steps, jax.jit(solver.optimal_steps)(all_starts()))


def test_solver_agrees_with_an_independent_search():
    """Steps and path energy from reset starts and from arbitrary states (any door state)."""
    rng = np.random.default_rng(0)
    table = start_table()
    picks = [(*table[i], 1) for i in rng.choice(len(table), 25, replace=False)]
    cells = model.free_cells()
    for _ in range(15):
        (r, c), (tr, tc) = (cells[i] for i in rng.choice(len(cells), 2, replace=False))
        picks.append((r, c, int(rng.integers(4)), tr, tc, int(rng.integers(1, 6))))
    picks = np.array(picks)
    row, col, o, tr, tc, door = picks.T
    first, energy = _follow_policy(ToyEnv(), make_state(row, col, o, tr, tc, door), horizon=30)
    steps = solver.solve().steps[tr, tc, row, col, o, door - 1]
    for i, (r, c, oi, ti, tj, d) in enumerate(picks.tolist()):
        want = model.fastest_then_cheapest(model.ModelState(r, c, oi, d, ti, tj))
        assert (int(steps[i]), int(first[i]), int(energy[i])) == (want[0], *want), picks[i]


def test_following_the_table_reaches_every_goal_in_exactly_the_optimal_count():
    first, _ = _follow_policy(ToyEnv(), all_starts(), horizon=25)
    np.testing.assert_array_equal(first, solver.optimal_steps_per_start())


def test_following_the_table_from_arbitrary_states_and_targets():
    rng = np.random.default_rng(1)
    cells = model.free_cells() + [(5, 5)]
    n = 3000
    pos = np.array([cells[i] for i in rng.integers(len(cells), size=n)])
    target = np.array([cells[i] for i in rng.integers(len(cells) - 1, size=n)])
    door = np.where((pos == (5, 5)).all(-1), 5, rng.integers(1, 6, size=n))
    start = make_state(
        pos[:, 0], pos[:, 1], rng.integers(0, 4, n), target[:, 0], target[:, 1], door
    )
    want = np.asarray(solver.optimal_steps(start))
    on_target = (pos == target).all(-1)
    first, _ = _follow_policy(ToyEnv(), start, horizon=30)
    # An agent already on its target succeeds on its first step (the solver's count is 0 there).
    np.testing.assert_array_equal(np.asarray(first), np.where(on_target, 1, want))


def test_tables_are_consistent_and_fast_to_build():
    start = time.perf_counter()
    fresh = solver.solve.__wrapped__()
    assert time.perf_counter() - start < 5.0
    cached = solver.solve()
    np.testing.assert_array_equal(fresh.steps, cached.steps)
    np.testing.assert_array_equal(fresh.action, cached.action)
    assert not cached.steps.flags.writeable
    steps = cached.steps
    standable = [(r, c) for r in range(11) for c in range(11) if not model.is_wall(r, c)]
    walls = [(r, c) for r in range(11) for c in range(11) if model.is_wall(r, c)]
    for r, c in walls:
        assert np.all(steps[r, c] == solver.UNREACHABLE)  # a target inside a wall
        assert np.all(steps[:, :, r, c] == solver.UNREACHABLE)  # an agent inside a wall
    for r, c in standable:
        assert np.all(steps[r, c, r, c] == 0)  # on the target
        reach = steps[r, c][tuple(np.array(standable).T)]  # every standable agent cell
        assert np.all(reach < solver.UNREACHABLE), (r, c)


def test_first_solve_inside_a_trace():
    """Regression: the cached tables were first built under a scan trace and leaked a tracer."""
    solver.solve.cache_clear()
    state = ToyEnv().reset_to(make_state(3, 3, 0, 3, 6), jax.random.key(0))
    action = jax.jit(lambda s: solver.optimal_action(s.env_state))(state)
    assert action.shape == (2,)
    assert solver.solve().steps[3, 6, 3, 3, 0, 0] == 13
