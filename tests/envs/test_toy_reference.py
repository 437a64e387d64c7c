"""Step-by-step agreement with episodes recorded from the authors' released ToyEnv."""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.envs.toy import ToyEnv, make_state

ATOL = 1e-5  # the recorded observations are rounded to 7 decimals
EPISODES = Path(__file__).resolve().parents[1] / "data" / "toy_reference_episodes.jsonl"


def _episodes():
    with open(EPISODES) as f:
        return [json.loads(line) for line in f]


@pytest.fixture(scope="module")
def episodes():
    return _episodes()


def test_reference_episodes_match_step_by_step(episodes):
    env = ToyEnv()
    step = jax.jit(env.step)
    assert len(episodes) == 48
    for ep in episodes:
        st = ep["start"]
        start = make_state(
            st["row"], st["col"], st["orientation"], st["target_row"], st["target_col"], st["door"]
        )
        state = env.reset_to(start, jax.random.key(0))
        np.testing.assert_allclose(state.obs["sensor"], ep["obs0"]["sensor"], atol=ATOL)
        np.testing.assert_allclose(
            state.obs["auxiliary_sensor"], ep["obs0"]["auxiliary_sensor"], atol=ATOL
        )
        for t, rec in enumerate(ep["steps"]):
            state = step(state, jnp.asarray(rec["action"]))
            s = state.env_state
            where = f"start {st}, step {t}"
            got = (int(s.row), int(s.col), int(s.orientation), int(s.door))
            want = tuple(rec["state"][k] for k in ("row", "col", "orientation", "door"))
            assert got == want, where
            assert float(state.reward) == pytest.approx(rec["reward"], abs=1e-6), where
            assert bool(state.done) == rec["done"], where
            assert bool(state.metrics["success"]) == rec["success"], where
            np.testing.assert_allclose(state.obs["sensor"], rec["obs"]["sensor"], atol=ATOL)
            np.testing.assert_allclose(
                state.obs["auxiliary_sensor"], rec["obs"]["auxiliary_sensor"], atol=ATOL
            )
