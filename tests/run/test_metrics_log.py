"""Chunk metrics: per-seed reduction against plain Python, JSONL lines, TensorBoard events."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hrl4in_jax.run.metrics_log import MetricsLog, reduce_chunk, seed_mean, truncate_after


def reference(values, episodes):
    """Plain-Python episode-weighted mean of one seed's updates; None without episodes."""
    total = sum(episodes)
    if total == 0:
        return None
    return sum(v * e for v, e in zip(values, episodes, strict=True) if e > 0) / total


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.lists(
            st.tuples(st.integers(0, 3), st.floats(-10, 10), st.floats(-10, 10)),
            min_size=3,
            max_size=3,
        ),
        min_size=1,
        max_size=3,
    )
)
def test_reduction_matches_a_plain_python_reference(seeds):
    episodes = np.array([[e for e, _, _ in s] for s in seeds], np.float32)  # [N, K]
    success = np.array([[v for _, v, _ in s] for s in seeds], np.float32)
    loss = np.array([[w for _, _, w in s] for s in seeds], np.float32)
    success[episodes == 0] = np.nan  # a learner may leave NaN where no episode finished
    out = reduce_chunk(
        {
            "episodes": episodes,
            "success": success,
            "loss/total": loss,
            "env_steps": np.cumsum(np.ones_like(loss), axis=1) * 8,
        }
    )
    for i, s in enumerate(seeds):
        assert out["episodes"][i] == sum(e for e, _, _ in s)
        assert out["env_steps"][i] == 24
        np.testing.assert_allclose(out["loss/total"][i], np.mean(loss[i], dtype=np.float64))
        expected = reference([float(x) for x in success[i]], [e for e, _, _ in s])
        if expected is None:
            assert out["success"][i] is None
        else:
            np.testing.assert_allclose(out["success"][i], expected, rtol=1e-5, atol=1e-5)


def test_seed_mean_skips_missing_values():
    assert seed_mean([1.0, None, 3.0]) == 2.0
    assert np.isnan(seed_mean([None]))


def test_log_writes_jsonl_and_tensorboard_and_truncates_on_resume(tmp_path):
    log = MetricsLog(tmp_path, tensorboard=True)
    for update in (10, 20, 30):
        log.write({"update": update, "env_steps": 8 * update, "steps_per_s": 5.0,
                   "success": [0.5, None], "loss/total": [1.0, 2.0]})  # fmt: skip
    log.close()
    assert [json.loads(x)["update"] for x in (tmp_path / "metrics.jsonl").open()] == [10, 20, 30]
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
    resumed = MetricsLog(tmp_path, tensorboard=False, resume_update=20, resume_env_steps=160)
    resumed.write({"update": 25, "env_steps": 200, "success": [1.0, 1.0]})
    resumed.close()
    assert [json.loads(x)["update"] for x in (tmp_path / "metrics.jsonl").open()] == [10, 20, 25]
    truncate_after(tmp_path / "metrics.jsonl", 10)
    assert len((tmp_path / "metrics.jsonl").read_text().splitlines()) == 1
