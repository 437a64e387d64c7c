"""The trainer CLI: presets, overrides, help, one-line errors, and a tiny end-to-end run."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import pytest

from hrl4in_jax import train
from hrl4in_jax.presets import DEFAULT_PRESET, PRESETS
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder

ENV = dict(os.environ, JAX_PLATFORMS="cpu")


def cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hrl4in_jax.train", *args],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=cwd,
        timeout=300,
    )


def test_help_lists_presets_and_fields():
    out = cli("--help")
    assert out.returncode == 0, out.stderr
    for text in (*PRESETS, "--ppo.lr", "--num-seeds", "--network.gru-size", "--resume",
                 "--run-dir", "--checkpoint-every", "[PRESET]"):  # fmt: skip
        assert text in out.stdout, text


def test_invalid_value_exits_2_with_one_line_naming_the_field():
    out = cli("--ppo.lr", "-1")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "error: ppo.lr: expected a finite number > 0, got -1.0"
    ]


def test_minibatches_must_divide_envs(capsys):
    assert train.main(["toy-ppo", "--num-envs", "12"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: ppo.num_minibatches: expected a divisor of num_envs=12, got 8"


@pytest.mark.parametrize("args", [["toy-nope"], ["--ppo.bogus", "1"], ["--num-envs", "many"]])
def test_unknown_preset_or_field_or_bad_type_is_a_usage_error(args):
    with pytest.raises(SystemExit) as exit_:
        train.parse(args)
    assert exit_.value.code == 2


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
