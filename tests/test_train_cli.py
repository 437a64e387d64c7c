"""The trainer CLI: presets, overrides, help, one-line errors, and tiny end-to-end runs.

The end-to-end test trains 2 + save + resume + 2 updates and 4 uninterrupted updates of the
default preset (toy HRL4IN, shrunk) in separate processes, a background job
(`tests/background.py`), and checks the final train states are equal bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import background
import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from hrl4in_jax import train
from hrl4in_jax.presets import DEFAULT_PRESET, PRESETS
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder

ENV = dict(os.environ, JAX_PLATFORMS="cpu")


def cli(*args: str, env=ENV) -> subprocess.Popen:
    return background.spawn([sys.executable, "-m", "hrl4in_jax.train", *args], env=env)


def cli_run(*args: str, env=ENV) -> subprocess.CompletedProcess:
    return background.finish(cli(*args, env=env), 300)


def test_help_lists_presets_and_fields():
    out = cli_run("--help")
    assert out.returncode == 0, out.stderr
    for text in (*PRESETS, "--ppo.lr", "--num-seeds", "--network.gru-size", "--resume",
                 "--run-dir", "--checkpoint-every", "[PRESET]"):  # fmt: skip
        assert text in out.stdout, text


def test_invalid_value_exits_2_with_one_line_naming_the_field():
    out = cli_run("--ppo.lr", "-1")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "error: ppo.lr: expected a finite number > 0, got -1.0"
    ]


def test_minibatches_must_divide_envs(capsys):
    assert train.main(["toy-ppo", "--num-envs", "12"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: ppo.num_minibatches: expected a divisor of num_envs=12, got 8"


def test_the_authors_shaping_on_the_default_preset_needs_its_per_cell_shaping_off(capsys):
    assert train.main(["--env.toy.shaped-reward"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "error: env.toy.shaping_per_cell: expected 0 while env.toy.shaped_reward (the authors' "
        "shaping) is on, got 0.1; switch one of the two off"
    )
    _, config, _ = train.parse(["--env.toy.shaped-reward", "--env.toy.shaping-per-cell", "0"])
    assert (config.env.toy.shaped_reward, config.env.toy.shaping_per_cell) == (True, 0.0)


def test_a_bad_env_count_is_named_before_what_depends_on_it(capsys):
    assert train.main(["--num-envs", "-3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: num_envs: expected a positive integer, got -3"


USAGE_ERRORS = {
    "preset": (["toy-nope"], f"preset: expected one of {', '.join(PRESETS)}, got 'toy-nope'"),
    "field": (["--ppo.bogus", "1"], "Unrecognized options: --ppo.bogus, 1"),
    "type": (["--num-envs", "many"], "Error parsing --num-envs: invalid literal for int()"),
    "choice": (["--algo", "nope"], "invalid choice 'nope' for argument '--algo'"),
}


@pytest.mark.parametrize("case", list(USAGE_ERRORS))
def test_unknown_preset_or_field_or_bad_type_is_one_line_exiting_2(case, capsys):
    args, expected = USAGE_ERRORS[case]
    assert train.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: ") and expected in err, err


def test_preset_then_overrides():
    preset, config, run = train.parse(
        ["toy-ppo", "--ppo.lr", "3e-4", "--num-seeds", "7", "--no-log-tensorboard"]
    )
    base = PRESETS["toy-ppo"].config
    assert preset == "toy-ppo"
    assert config == dataclasses.replace(
        base, ppo=dataclasses.replace(base.ppo, lr=3e-4), num_seeds=7
    )
    assert run == RunConfig(log_tensorboard=False)
    assert train.parse([]) == (DEFAULT_PRESET, PRESETS[DEFAULT_PRESET].config, RunConfig())


def saved_run(tmp_path):
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config("toy-ppo", PRESETS["toy-ppo"].config, RunConfig(checkpoint_every=3))
    return folder


def test_resume_starts_from_the_saved_config(tmp_path):
    folder = saved_run(tmp_path)
    preset, config, run = train.parse(["--resume", str(folder.path), "--total-env-steps", "99999"])
    assert preset == "toy-ppo"
    assert config == dataclasses.replace(PRESETS["toy-ppo"].config, total_env_steps=99999)
    assert run == RunConfig(checkpoint_every=3, resume=str(folder.path))


def test_resume_with_a_differing_config_lists_the_fields(tmp_path, capsys):
    folder = saved_run(tmp_path)
    args = ["--resume", str(folder.path), "--ppo.lr", "5e-4", "--seed", "3"]
    assert train.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: resume: the config differs")
    assert "ppo.lr (0.0001 → 0.0005)" in err and "seed (0 → 3)" in err


def test_resume_of_a_folder_without_a_run_is_one_line(tmp_path, capsys):
    assert train.main(["--resume", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: resume:") and "not found" in err


TINY = ["--num-envs", "4", "--num-steps", "8", "--network.hidden-size", "8",
        "--network.gru-size", "8", "--ppo.num-minibatches", "2", "--ppo.update-epochs", "1",
        "--total-env-steps", "128", "--chunk-updates", "2", "--progress", "off"]  # fmt: skip


def saved_state(run_dir, step):
    """The checkpointed train state as saved, read without building the learner."""
    manager = ocp.CheckpointManager((run_dir / "checkpoints").absolute())
    return manager.restore(step, args=ocp.args.StandardRestore())


@background.job
def tiny_runs(folder: Path) -> tuple[Path, dict[str, subprocess.CompletedProcess]]:
    """2 updates, then a resume to 4 beside an uninterrupted 4, in their own processes."""
    cached = dict(  # the later processes reuse the first one's compiled chunk
        ENV,
        JAX_COMPILATION_CACHE_DIR=str(folder / "xla"),
        JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
    )
    run_dir = folder / "run"
    first = background.finish(
        cli(*TINY, "--run-dir", str(run_dir), "--stop-after-updates", "2", env=cached), 300
    )
    if first.returncode:
        return folder, dict(first=first)
    later = dict(
        second=cli("--resume", str(run_dir), env=cached),
        whole=cli(*TINY, "--run-dir", str(folder / "whole"), "--no-log-tensorboard", env=cached),
    )
    return folder, dict(first=first, **{k: background.finish(p, 300) for k, p in later.items()})


def test_tiny_run_then_resume_writes_every_run_file_and_matches_one_run():
    folder, runs = tiny_runs.result()
    run_dir = folder / "run"
    first, second, whole = (runs.get(name) for name in ("first", "second", "whole"))
    assert first.returncode == 0, first.stderr
    assert "stopped after update 2 of 4" in first.stdout
    assert second.returncode == 0, second.stderr
    assert "success rate" in second.stdout.splitlines()[-1]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["updates"] == 4
    assert summary["latest_checkpoint"] == 4 and json.loads(second.stdout.splitlines()[0])
    records = [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["update"] for r in records] == [2, 4]
    for key in ("env_steps", "steps_per_s", "wall_s", "success", "episode_return",
                "episode_length", "loss/total", "loss/entropy", "approx_kl"):  # fmt: skip
        assert key in records[-1], key
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == ["2", "4"]
    assert list((run_dir / "tb").glob("events.out.tfevents.*"))
    assert RunFolder(run_dir).read_config()[1].total_env_steps == 128
    assert whole.returncode == 0, whole.stderr
    resumed, uninterrupted = saved_state(run_dir, 4), saved_state(folder / "whole", 4)
    assert jax.tree.structure(resumed) == jax.tree.structure(uninterrupted)
    for a, b in zip(jax.tree.leaves(resumed), jax.tree.leaves(uninterrupted), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_a_budget_past_the_int32_update_count_is_one_line_before_any_folder(tmp_path, capsys):
    """Regression: an OverflowError traceback once the run folder existed, which then refused
    the next attempt."""
    run_dir = tmp_path / "run"
    assert train.main(["toy-ppo", "--total-env-steps", str(10**14), "--run-dir", str(run_dir)]) == 2
    err = capsys.readouterr().err.strip()
    spu = PRESETS["toy-ppo"].config.steps_per_update
    assert err == (
        f"error: total_env_steps: expected at most {(2**31 - 1) * spu + spu - 1} (2147483647 "
        f"updates of num_envs × num_steps = {spu}, the learners' int32 update count), "
        f"got 100000000000000"
    )
    assert not run_dir.exists()
    assert train.main(["toy-ppo", "--seed", str(2**32)]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: seed: expected an integer in 0 … 4294967295, got 4294967296"
    )


@pytest.mark.parametrize("where", ["file", "under_a_file"])
def test_a_run_dir_that_is_a_file_is_one_line(tmp_path, capsys, where):
    (tmp_path / "file").write_text("")
    run_dir = tmp_path / "file" if where == "file" else tmp_path / "file" / "run"
    assert train.main(["toy-ppo", "--run-dir", str(run_dir)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: run_dir: ") and str(run_dir) in err


def test_the_closing_report_repeats_a_divergence_warning():
    summary = dict(status="complete", env_steps_per_seed=64, success=[1.0], success_mean=1.0,
                   run_dir="runs/x", message="", divergence=None)  # fmt: skip
    assert train.report(summary) == (
        "complete: 64 env steps per seed, success rate 1.000 (per seed: 1.00); run folder runs/x"
    )
    summary["divergence"] = {"update": 3, "message": "the run looks diverged at update 3 (...)"}
    assert train.report(summary).splitlines()[1:] == [
        "warning: the run looks diverged at update 3 (...)"
    ]
