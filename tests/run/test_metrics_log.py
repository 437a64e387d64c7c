"""Chunk metrics: per-seed reduction against plain Python, JSONL lines, TensorBoard events."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tensorboardX.proto.event_pb2 import Event

from hrl4in_jax.run.metrics_log import (
    MetricsLog,
    MetricsLogError,
    read_records,
    reduce_chunk,
    seed_mean,
    truncate_after,
)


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


def tensorboard_events(folder):
    """Every event of the TFRecord event files in `folder` (length, crc, data, crc)."""
    events = []
    for path in sorted(folder.glob("events.out.tfevents.*")):
        data, at = path.read_bytes(), 0
        while at < len(data):
            (length,) = struct.unpack("Q", data[at : at + 8])
            events.append(Event.FromString(data[at + 12 : at + 12 + length]))
            at += 12 + length + 4
    return events


def test_tensorboard_gets_each_scalar_and_a_resume_marks_its_purge_step(tmp_path):
    log = MetricsLog(tmp_path, tensorboard=True)
    log.write({"update": 1, "env_steps": 8, "steps_per_s": 5.0, "success": [0.5, 1.0]})
    log.close()
    scalars = {
        (v.tag, e.step, round(v.simple_value, 3))
        for e in tensorboard_events(tmp_path / "tb")
        for v in e.summary.value
    }
    assert scalars == {
        ("perf/steps_per_s", 8, 5.0),
        ("success", 8, 0.75),
        ("success/seed0", 8, 0.5),
        ("success/seed1", 8, 1.0),
    }
    MetricsLog(tmp_path, tensorboard=True, resume_update=1, resume_env_steps=8).close()
    purges = [e.step for e in tensorboard_events(tmp_path / "tb") if e.HasField("session_log")]
    assert purges == [9]


def lines(*records, tail=""):
    return "".join(json.dumps(r) + "\n" for r in records) + tail


def test_a_torn_last_line_is_left_out_and_dropped_on_resume(tmp_path):
    """Regression: a line half-written by a crash or a full disk blocked --resume."""
    path = tmp_path / "metrics.jsonl"
    path.write_text(lines({"update": 3}, {"update": 6}, tail='{"update": 9, "env_st'))
    assert [r["update"] for r in read_records(path)] == [3, 6]
    truncate_after(path, 6)
    assert path.read_text() == lines({"update": 3}, {"update": 6})
    path.write_text(lines({"update": 3}, {"update": 6}) + '{"upd\x00\x00\n{"update": 9}\n')
    truncate_after(path, 6)  # lines past the checkpoint's record go, damaged or not
    assert path.read_text() == lines({"update": 3}, {"update": 6})


def test_a_damaged_line_before_the_checkpoint_is_one_line_naming_file_and_line(tmp_path):
    path = tmp_path / "metrics.jsonl"
    text = lines({"update": 3}) + "garbage\n" + lines({"update": 6}, {"update": 9})
    path.write_text(text)
    with pytest.raises(MetricsLogError) as error:
        truncate_after(path, 6)
    message = str(error.value)
    assert message.startswith(
        f"metrics_log: line 2 of {path} is damaged before the record of update 6 (JSONDecodeError"
    )
    assert "\n" not in message and message.endswith("; repair or delete that line")
    assert path.read_text() == text  # unchanged
    with pytest.raises(MetricsLogError, match=r"^metrics_log: line 2 of .* is damaged \("):
        read_records(path)
