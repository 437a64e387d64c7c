"""The chunked runner: ≡ one uninterrupted scan, exact resume, seeds, and the non-finite guard."""

from __future__ import annotations

import dataclasses
import json
import os
import signal

import jax
import numpy as np
import pytest
from fake_learner import make_fake_learner, tiny_config

from hrl4in_jax.learners.api import Learner, run_updates
from hrl4in_jax.run import runner, seed_chunks
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder

QUIET = RunConfig(progress="off", log_tensorboard=False, checkpoint_every=1)
LEARNER = make_fake_learner()


@pytest.fixture(scope="module")
def chunks():
    """The fake learner's compiled chunks, shared so each chunk length compiles once."""
    return runner.SeedChunks(LEARNER)


def assert_trees_equal(a, b):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def latest_state(folder, learner, config):
    keys = runner.seed_keys(config.seed, config.num_seeds)
    abstract = runner.SeedChunks(learner).abstract_state(keys)
    return Checkpoints(folder.checkpoints_path, keep=3).restore(abstract)


def uninterrupted(learner, config, num_updates):
    keys = runner.seed_keys(config.seed, config.num_seeds)
    states = jax.vmap(learner.init)(keys)
    return jax.vmap(lambda s: run_updates(learner, s, num_updates))(states)


def test_chunked_run_equals_one_uninterrupted_scan(tmp_path, chunks):
    learner, config = LEARNER, tiny_config(7, num_seeds=2)  # chunks of 3, 3, 1
    folder = RunFolder(tmp_path / "run").create()
    summary = runner.run_chunked(chunks, config, QUIET, folder, "test")
    assert summary["status"] == "complete" and summary["updates"] == 7
    step, state = latest_state(folder, learner, config)
    expected, metrics = uninterrupted(learner, config, 7)
    assert step == 7
    assert_trees_equal(state, expected)
    last = json.loads(folder.metrics_path.read_text().splitlines()[-1])
    np.testing.assert_allclose(last["loss/total"], np.asarray(metrics["loss/total"])[:, -1])


def test_resume_continues_the_identical_trajectory(tmp_path, chunks):
    learner, config = LEARNER, tiny_config(8, num_seeds=2)
    whole = RunFolder(tmp_path / "whole").create()
    runner.run_chunked(chunks, config, QUIET, whole, "test")
    split = RunFolder(tmp_path / "split").create()
    first = runner.run_chunked(
        chunks, config, dataclasses.replace(QUIET, stop_after_updates=4), split, "test"
    )
    assert first["status"] == "stopped" and first["latest_checkpoint"] == 4
    fresh = runner.SeedChunks(make_fake_learner())  # as a new process would build it
    second = runner.run_chunked(fresh, config, QUIET, split, "test", resume=True)
    assert second["status"] == "complete" and second["updates"] == 8
    assert_trees_equal(latest_state(split, learner, config), latest_state(whole, learner, config))
    records = [json.loads(line) for line in split.metrics_path.read_text().splitlines()]
    assert [r["update"] for r in records] == [3, 4, 7, 8]
    earlier = records[1]["run_wall_s"]  # the first invocation's, at its checkpoint
    assert 0 < earlier <= first["run_wall_s"] == first["wall_s"]
    assert second["run_wall_s"] == pytest.approx(earlier + second["wall_s"], abs=2e-3)
    assert records[2]["run_wall_s"] == pytest.approx(earlier + records[2]["wall_s"], abs=2e-3)


def test_resume_drops_log_lines_written_after_the_checkpoint(tmp_path, chunks):
    config = tiny_config(9, num_seeds=2)
    folder = RunFolder(tmp_path / "run").create()
    sparse = dataclasses.replace(QUIET, checkpoint_every=2, stop_after_updates=6)
    runner.run_chunked(chunks, config, sparse, folder, "test")  # logs 3, 6; saves 6 (the end)
    with folder.metrics_path.open("a") as f:  # as if a crash came after logging update 9
        f.write(json.dumps({"update": 9, "env_steps": 72}) + "\n")
    runner.run_chunked(chunks, config, QUIET, folder, "test", resume=True)
    updates = [json.loads(line)["update"] for line in folder.metrics_path.read_text().splitlines()]
    assert updates == [3, 6, 9]


def test_resume_before_the_first_checkpoint_starts_at_update_0(tmp_path, chunks):
    """A run killed in its first chunks (or whose first save failed) continues in its folder."""
    config = tiny_config(6, num_seeds=2)
    folder = RunFolder(tmp_path / "run").create()
    folder.metrics_path.write_text(json.dumps({"update": 3, "run_wall_s": 9.0}) + '\n{"upd')
    summary = runner.run_chunked(chunks, config, QUIET, folder, "test", resume=True)
    assert summary["status"] == "complete" and summary["updates"] == 6
    assert summary["run_wall_s"] == summary["wall_s"]
    assert_trees_equal(
        latest_state(folder, LEARNER, config)[1], uninterrupted(LEARNER, config, 6)[0]
    )
    updates = [json.loads(line)["update"] for line in folder.metrics_path.read_text().splitlines()]
    assert updates == [3, 6]


def test_seed_i_of_a_vmapped_run_equals_that_seed_alone():
    learner, config = LEARNER, tiny_config(3, num_seeds=3)
    together, _ = uninterrupted(learner, config, 3)
    key = runner.seed_keys(config.seed, 3)[1]
    alone, _ = run_updates(learner, learner.init(key), 3)
    assert_trees_equal(jax.tree.map(lambda x: x[1], together), alone)
    np.testing.assert_array_equal(runner.seed_keys(0, 1)[0], runner.seed_keys(0, 3)[0])


def test_one_compiled_chunk_is_reused():
    chunks = runner.SeedChunks(LEARNER)
    states = chunks.init(runner.seed_keys(0, 2))
    for _ in range(3):
        states, metrics, finite = chunks.run(states, 3)
    assert chunks.compiled_lengths == [3]
    assert metrics["loss/total"].shape == (2, 3) and finite.tolist() == [True, True]


def test_nonfinite_params_stop_the_run_and_keep_the_last_good_checkpoint(tmp_path):
    config = tiny_config(9, num_seeds=2)  # chunks 1–3, 4–6 (NaN at 5), 7–9
    folder = RunFolder(tmp_path / "run").create()
    poisoned = runner.SeedChunks(make_fake_learner(nan_at_update=5))
    summary = runner.run_chunked(poisoned, config, QUIET, folder, "test")
    assert summary["status"] == "nonfinite"
    assert "updates 4–6" in summary["message"] and "update 3" in summary["message"]
    assert summary["updates"] == 3 and summary["latest_checkpoint"] == 3
    step, state = latest_state(folder, LEARNER, config)
    assert step == 3
    assert_trees_equal(state, uninterrupted(LEARNER, config, 3)[0])
    assert len(folder.metrics_path.read_text().splitlines()) == 1
    assert json.loads(folder.summary_path.read_text())["status"] == "nonfinite"


def test_nonfinite_metric_alone_also_stops():
    raw = {"loss/total": np.array([[1.0, np.nan]]), "episode_return": np.array([[np.nan, 1.0]])}
    assert runner.nonfinite_metrics(raw) == ["loss/total"]
    assert runner.nonfinite_metrics({"nonfinite": np.array([[0, 1]])}) == ["nonfinite"]
    assert runner.nonfinite_metrics({"nonfinite": np.array([[0, 0]])}) == []


def test_resume_of_a_run_killed_after_its_final_checkpoint_rewrites_its_summary(tmp_path, chunks):
    """Regression: such a run had no summary.json and --resume refused ("already did 3 of 3")."""
    config = tiny_config(3, num_seeds=2)
    folder = RunFolder(tmp_path / "run").create()
    whole = runner.run_chunked(chunks, config, QUIET, folder, "test")
    folder.summary_path.unlink()  # as if killed between the final checkpoint and the summary
    again = runner.run_chunked(chunks, config, QUIET, folder, "test", resume=True)
    assert json.loads(folder.summary_path.read_text()) == again
    assert again["status"] == "complete" and "summary is rewritten" in again["message"]
    timing = ("message", "wall_s", "run_wall_s", "compile_s", "steps_per_s")
    assert {k: v for k, v in again.items() if k not in timing} == {
        k: v for k, v in whole.items() if k not in timing
    }
    last = json.loads(folder.metrics_path.read_text().splitlines()[-1])
    assert again["run_wall_s"] == last["run_wall_s"] and again["steps_per_s"] is None
    shorter = dataclasses.replace(config, total_env_steps=16)
    with pytest.raises(ValueError, match=r"^total_env_steps: the run already did 3 updates, more "):
        runner.run_chunked(chunks, shorter, QUIET, folder, "test", resume=True)


def signalling_learner(at_update: int):
    """The fake learner, sending this process one SIGTERM from inside update `at_update`."""
    inner, sent = make_fake_learner(), []

    def send(step):
        if int(step) == at_update and not sent:
            sent.append(step)
            os.kill(os.getpid(), signal.SIGTERM)

    def update(state):
        new, metrics = inner.update(state)
        jax.debug.callback(send, new["update"])
        return new, metrics

    return Learner(init=inner.init, update=update)


def test_sigterm_stops_after_the_chunk_with_a_checkpoint_and_resumes(tmp_path, chunks):
    config = tiny_config(9, num_seeds=2)
    folder = RunFolder(tmp_path / "run").create()
    rare = dataclasses.replace(QUIET, checkpoint_every=100)
    handler = signal.getsignal(signal.SIGTERM)
    signalling = runner.SeedChunks(signalling_learner(2))
    summary = runner.run_chunked(signalling, config, rare, folder, "t")
    assert summary["status"] == "interrupted" and summary["updates"] == 3
    assert Checkpoints(folder.checkpoints_path, keep=3).steps() == [3]
    assert signal.getsignal(signal.SIGTERM) is handler  # put back
    runner.run_chunked(chunks, config, QUIET, folder, "t", resume=True)
    assert_trees_equal(
        latest_state(folder, LEARNER, config)[1], uninterrupted(LEARNER, config, 9)[0]
    )


def test_a_chunk_out_of_device_memory_is_one_line_naming_the_batch_and_keeps_the_run(tmp_path):
    config = tiny_config(6, num_seeds=2)
    folder = RunFolder(tmp_path / "run").create()
    stop = dataclasses.replace(QUIET, stop_after_updates=3)
    runner.run_chunked(runner.SeedChunks(LEARNER), config, stop, folder, "t")
    full = runner.SeedChunks(LEARNER)
    oom = (
        "RESOURCE_EXHAUSTED: Out of memory while trying to allocate 36.29GiB. [executable_name='x']"
    )

    def out_of_memory(states):
        raise jax.errors.JaxRuntimeError(oom)

    full._compiled[3] = out_of_memory  # as the device would answer a chunk too large for it
    with pytest.raises(ValueError) as error:
        runner.run_chunked(full, config, QUIET, folder, "t", resume=True)
    message = str(error.value)
    assert message.startswith("num_envs: one chunk of updates does not fit in memory (Out of")
    assert "allocate 36.29GiB)" in message and "num_minibatches" in message and "\n" not in message
    assert Checkpoints(folder.checkpoints_path, keep=3).steps() == [3]


def test_a_run_diverging_short_of_nan_is_a_warning_and_in_the_summary(tmp_path, capsys):
    """Regression: lr 1e6 trained to value loss 2e11 and weights 8e6, reported "complete"."""
    config = tiny_config(6, num_seeds=2)
    wild = runner.SeedChunks(make_fake_learner(lr=1e5), params_of=lambda s: s["params"])
    folder = RunFolder(tmp_path / "run").create()
    stop = dataclasses.replace(QUIET, stop_after_updates=3)
    first = runner.run_chunked(wild, config, stop, folder, "t")
    assert first["divergence"]["update"] == 3
    message = first["divergence"]["message"]
    assert message.startswith("the run looks diverged at update 3 (loss/total ")
    assert "> 1e+08 (seeds 0, 1); largest |parameter| " in message
    assert "> 1e+04 (seeds 0, 1)); " in message and "lower the learning rate" in message
    assert capsys.readouterr().err.strip().splitlines() == [f"warning: {message}"]
    second = runner.run_chunked(wild, config, QUIET, folder, "t", resume=True)
    assert second["status"] == "complete" and second["divergence"] == first["divergence"]
    assert capsys.readouterr().err == ""  # warned once, where it began
    record = json.loads(folder.metrics_path.read_text().splitlines()[-1])
    assert min(record["param_max_abs"]) > 1e4


def test_a_healthy_run_reports_no_divergence(tmp_path, chunks):
    folder = RunFolder(tmp_path / "run").create()
    healthy = runner.SeedChunks(LEARNER, params_of=lambda s: s["params"])
    summary = runner.run_chunked(healthy, tiny_config(3, num_seeds=2), QUIET, folder, "t")
    assert summary["divergence"] is None
    record = json.loads(folder.metrics_path.read_text().splitlines()[-1])
    assert 0 < max(record["param_max_abs"]) < 10


def test_over_seeds_runs_one_seed_unbatched_and_several_vmapped():
    """One seed skips vmap (whose batching of nested loops doubles a door update's trace); the
    seed axis comes back either way."""
    traced = []

    def fn(tree):
        traced.append(jax.tree.map(lambda x: x.shape, tree))
        return {"sum": tree["a"].sum() + tree["b"], "b": tree["b"]}

    for n in (1, 3):
        tree = {"a": jax.numpy.arange(n * 4.0).reshape(n, 4), "b": jax.numpy.arange(n * 1.0)}
        out = jax.jit(seed_chunks.over_seeds(fn))(tree)
        assert out["sum"].shape == out["b"].shape == (n,)
        np.testing.assert_array_equal(out["sum"], tree["a"].sum(axis=1) + tree["b"])
    assert traced[0] == {"a": (4,), "b": ()}  # one seed: traced on the seed itself
