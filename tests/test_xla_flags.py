"""The XLA flags the package's entry points set (importing it sets none), and a regression: a
program vmapped over seeds that hung jaxlib 0.10's CPU runtime. (The scheduler deadlock's
regression is the HRL4IN learning check, `tests/learners/test_hrl4in.py`, which runs its program
in a fresh process for that reason.)"""

import os
import subprocess
import sys
from pathlib import Path

import background
import jax
import pytest

from hrl4in_jax import xla_flags
from hrl4in_jax.envs import registry

INIT_SCRIPT = """
import dataclasses, jax
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.learners import ppo
from hrl4in_jax.run.runner import SeedChunks, seed_keys
cfg = dataclasses.replace(PRESETS["toy-ppo"].config, num_envs=8, num_seeds=4)
jax.block_until_ready(SeedChunks(ppo.learner(cfg)).init(seed_keys(0, 4)))
print("finished")
"""


@background.job
def four_seed_init(folder: Path) -> subprocess.CompletedProcess:
    return background.fresh_python(INIT_SCRIPT, timeout_s=240)


def test_four_seed_init_with_dense_256_finishes_on_cpu():
    """Batched QRs of the orthogonal init (4 seeds, toy-ppo's Dense 256) used to hang."""
    run = four_seed_init.result()
    assert "finished" in run.stdout, run.stderr[-2000:]


def test_flags_are_added_once_and_a_users_setting_wins(monkeypatch):
    monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda _: "0.10.2")
    monkeypatch.setenv("XLA_FLAGS", "--xla_dump_to=/tmp/x")
    xla_flags.apply()
    xla_flags.apply()
    flags = os.environ["XLA_FLAGS"]
    assert flags.startswith("--xla_dump_to=/tmp/x ")
    assert flags.count(xla_flags.CPU_SCHEDULER_FLAG) == 1
    assert flags.count(f"{xla_flags.GPU_DETERMINISM_FLAG}=true") == 1
    mine = f"{xla_flags.CPU_SCHEDULER_FLAG}=true {xla_flags.GPU_DETERMINISM_FLAG}=false"
    monkeypatch.setenv("XLA_FLAGS", mine)
    xla_flags.apply()
    assert os.environ["XLA_FLAGS"] == mine


def test_other_jaxlib_versions_get_only_the_gpu_flag(monkeypatch):
    monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda _: "0.11.2")
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    xla_flags.apply()
    assert os.environ["XLA_FLAGS"] == f"{xla_flags.GPU_DETERMINISM_FLAG}=true"


IMPORT_THEN_CLI = """
import os, sys
import hrl4in_jax, hrl4in_jax.envs, hrl4in_jax.learners, hrl4in_jax.eval
print(repr(os.environ.get("XLA_FLAGS")))
from hrl4in_jax import train
assert train.main(["toy-quick", "--num-envs", "0"]) == 2  # bad input: flags set, then refused
print(repr(os.environ.get("XLA_FLAGS")))
"""


@background.job
def import_then_cli(folder: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in background.package_flags_env().items() if k != "XLA_FLAGS"}
    return background.run([sys.executable, "-c", IMPORT_THEN_CLI], 240, env=env)


def test_importing_sets_no_flags_and_the_cli_sets_them_at_entry():
    run = import_then_cli.result()
    printed = run.stdout.strip().splitlines()
    assert printed[0] == "None", run.stderr[-2000:]
    assert xla_flags.GPU_DETERMINISM_FLAG in printed[-1], run.stderr[-2000:]


def test_program_options_apply_on_the_cpu_only_with_the_jaxlib_they_were_measured_on(
    monkeypatch,
):
    options = (("xla_cpu_use_fusion_emitters", False),)
    monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda _: "0.10.2")
    assert xla_flags.cpu_program_options(options) == {"xla_cpu_use_fusion_emitters": False}
    assert xla_flags.cpu_program_options(()) is None
    monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda _: "0.11.2")
    assert xla_flags.cpu_program_options(options) is None
    monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda _: "0.10.2")
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert xla_flags.cpu_program_options(options) is None


@pytest.mark.skipif(
    not xla_flags._jaxlib_version().startswith(xla_flags.MEASURED_CPU_OPTIONS_JAXLIB),
    reason="the door's CPU options are for the jaxlib they were measured on",
)
def test_the_door_names_its_program_options_and_the_toy_none():
    assert registry.compiler_options("door") == {"xla_cpu_use_fusion_emitters": False}
    assert registry.compiler_options("toy") is None
    double = registry.jit("door", lambda x: 2 * x)  # the options reach XLA, which accepts them
    assert float(double(jax.numpy.float32(1.5))) == 3.0
