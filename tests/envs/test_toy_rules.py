"""Step-by-step agreement of the jax ToyEnv with the plain-Python model of the spec's rules."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import toy_rules_model as model

from hrl4in_jax.envs.toy import ToyEnv, make_state

HORIZON = 40
ATOL = 1e-6

# (row, col, o, door, target_row, target_col, step_count): each a place where a rule bites.
HAND_PICKED = [
    (5, 4, 0, 1, 5, 6, 0),  # door front, facing the closed door
    (5, 4, 0, 4, 5, 7, 0),  # one slide-up from open; forward uses the old door state
    (5, 4, 1, 1, 5, 6, 0),  # door front facing north: a turn right then faces the door
    (5, 6, 2, 5, 5, 4, 0),  # right door front, facing the open door
    (5, 6, 3, 3, 1, 1, 0),  # right door front, facing away
    (5, 5, 0, 5, 5, 8, 0),  # standing in the open door cell
    (5, 5, 2, 5, 3, 2, 0),  # in the door cell facing west
    (5, 7, 2, 4, 5, 6, 0),  # success on a step that also opens the door (forward + slide-up)
    (4, 4, 3, 5, 5, 6, 0),  # above the door front with the door open
    # the rest: walls, corners, the time limit
    (1, 1, 1, 1, 9, 9, 0),  # corner, facing the border
    (9, 9, 3, 1, 1, 1, 0),  # corner, facing the border
    (1, 4, 0, 1, 1, 6, 0),  # against the middle wall
    (9, 6, 2, 1, 9, 4, 0),  # against the middle wall from the right
    (6, 4, 1, 2, 2, 8, 495),  # near the time limit
    (3, 3, 0, 1, 3, 3, 0),  # starts on its target: the first step succeeds
]

NUM_DOOR_CASES = 9


def _random_starts(rng: np.random.Generator, count: int) -> list[tuple]:
    cells = model.free_cells()
    starts = []
    for _ in range(count):
        row, col = cells[rng.integers(len(cells))]
        target_row, target_col = cells[rng.integers(len(cells))]
        n = int(rng.choice([0, 0, 0, 470 + rng.integers(30)]))
        starts.append(
            (row, col, int(rng.integers(4)), int(rng.integers(1, 6)), target_row, target_col, n)
        )
    return starts


def _random_actions(rng: np.random.Generator, count: int) -> np.ndarray:
    """Half uniform, half biased to forward and slide-up to open doors.  # [count, T, 2]"""
    uniform = np.stack(
        [rng.integers(0, 4, (count, HORIZON)), rng.integers(0, 3, (count, HORIZON))], -1
    )
    biased = np.stack(
        [
            rng.choice(4, (count, HORIZON), p=[0.1, 0.2, 0.2, 0.5]),
            rng.choice(3, (count, HORIZON), p=[0.3, 0.5, 0.2]),
        ],
        -1,
    )
    return np.where(rng.random((count, 1, 1)) < 0.5, uniform, biased).astype(np.int32)


def _rollout(env: ToyEnv, start: tuple, actions: jax.Array):
    """One episode of `actions` from `start`, every step's state returned.  # leaves [T, ...]"""
    row, col, o, door, target_row, target_col, n = start
    state = env.reset_to(
        make_state(row, col, o, target_row, target_col, door, n), jax.random.key(0)
    )

    def body(state, action):
        state = env.step(state, action)
        return state, state

    return jax.lax.scan(body, state, actions)[1]


@pytest.fixture(scope="module")
def batched_rollout():
    env = ToyEnv(global_map=True)
    return jax.jit(jax.vmap(lambda start, actions: _rollout(env, start, actions)))


def _run_and_compare(batched_rollout, starts: list[tuple], actions: np.ndarray) -> None:
    """Runs every episode in the env (one batched call) and the model, then compares per field."""
    columns = tuple(jnp.asarray(c, jnp.int32) for c in zip(*starts, strict=True))
    got = jax.device_get(batched_rollout(columns, jnp.asarray(actions)))
    es = got.env_state
    env_out = {
        "pose": np.stack([es.row, es.col, es.orientation, es.door, es.step_count], -1),
        "reward": got.reward,
        "terminated": got.terminated,
        "truncated": got.truncated,
        "success": got.metrics["success"],
        "energy": got.metrics["energy"],
        **got.obs,
    }
    runs = [
        model.rollout(model.ModelState(*start), acts)
        for start, acts in zip(starts, actions, strict=True)
    ]
    want = {k: np.stack([r[k] for r in runs]) for k in runs[0]}  # [N, T, ...]
    want["success"] = want["terminated"]
    for field, value in want.items():
        bad = ~(np.abs(env_out[field].astype(float) - value) <= ATOL)
        bad = bad.reshape(bad.shape[0], bad.shape[1], -1).any(-1)  # [N, T]
        if bad.any():
            i, t = np.argwhere(bad)[0]
            pytest.fail(
                f"{field} differs at start {starts[i]}, step {t}, "
                f"actions {actions[i, : t + 1].tolist()}: "
                f"env {env_out[field][i, t].tolist()}, model {value[i, t].tolist()}"
            )


def test_random_states_and_actions_match_the_model(batched_rollout):
    rng = np.random.default_rng(0)
    starts = _random_starts(rng, 150)
    _run_and_compare(batched_rollout, starts, _random_actions(rng, len(starts)))


def test_hand_picked_states_match_the_model(batched_rollout):
    rng = np.random.default_rng(1)
    starts = [s for s in HAND_PICKED for _ in range(8)]
    _run_and_compare(batched_rollout, starts, _random_actions(rng, len(starts)))


def test_scripted_door_sequences_match_the_model(batched_rollout):
    """Every two-action prefix from the door states, then four slide-ups and forwards."""
    pairs = [(b, a) for b in range(4) for a in range(3)]
    tail = [(0, 1)] * 4 + [(3, 0)] * 3 + [(2, 2), (1, 2), (3, 1)]
    starts, actions = [], []
    for start in HAND_PICKED[:NUM_DOOR_CASES]:
        for first in pairs:
            for second in pairs:
                starts.append(start)
                actions.append([first, second] + tail)
    _run_and_compare(batched_rollout, starts, np.asarray(actions, np.int32))


def test_model_success_on_a_door_opening_step():
    """The hand-picked case: forward onto the target and a slide-up that opens the door."""
    s = model.ModelState(5, 7, 2, 4, 5, 6)
    out = model.step(s, 3, 1)
    assert (s.row, s.col, s.door) == (5, 6, 5)
    assert out.terminated and out.reward == pytest.approx(10 - 0.002)
