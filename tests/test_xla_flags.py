"""The XLA flags the package sets, and regressions: programs vmapped over seeds that deadlocked
in jaxlib 0.10's CPU runtime."""

import os
import subprocess
import sys

from hrl4in_jax import xla_flags

SCRIPT = """
import dataclasses, jax
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.api import run_updates
cfg = PRESETS["toy-hrl4in-quick"].config
cfg = dataclasses.replace(cfg, num_steps=32, total_env_steps=32 * 32 * 4)
learner = hrl4in.make_train(cfg)
states = jax.jit(jax.vmap(learner.init))(jax.random.split(jax.random.PRNGKey(0), 2))
out = jax.jit(jax.vmap(lambda s: run_updates(learner, s, 1)))(states)
jax.block_until_ready(out)
print("finished")
"""


def test_two_seed_hrl4in_update_finishes_on_cpu():
    _finishes(SCRIPT)


INIT_SCRIPT = """
import dataclasses, jax
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.learners import ppo
from hrl4in_jax.run.runner import SeedChunks, seed_keys
cfg = dataclasses.replace(PRESETS["toy-ppo"].config, num_envs=8, num_seeds=4)
jax.block_until_ready(SeedChunks(ppo.make_train(cfg)).init(seed_keys(0, 4)))
print("finished")
"""


def _finishes(script: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    run = subprocess.run(
        [sys.executable, "-c", script],
        env=dict(env, JAX_PLATFORMS="cpu"),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert "finished" in run.stdout, run.stderr[-2000:]


def test_four_seed_init_with_dense_256_finishes_on_cpu():
    """Batched QRs of the orthogonal init (4 seeds, toy-ppo's Dense 256) used to hang."""
    _finishes(INIT_SCRIPT)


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
