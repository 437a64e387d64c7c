"""The run folder's config round trip, and which config changes a resume accepts."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest
import yaml

from hrl4in_jax.config import NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.run import config_io
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder, check_resumable

CONFIG = TrainConfig(network=NetworkConfig(gru_size=32), ppo=PPOConfig(lr=3e-4), num_seeds=3)


def test_config_round_trips_through_the_run_folder(tmp_path):
    folder = RunFolder(tmp_path / "run").create()
    run = RunConfig(checkpoint_every=4, progress="lines")
    folder.write_config("toy-ppo", CONFIG, run)
    assert folder.read_config() == ("toy-ppo", CONFIG, run)
    assert isinstance(folder.read_config()[1].network.conv_features, tuple)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_round_trips_through_the_run_folder(tmp_path, name):
    """Optional tuples and sections (the HRL stds, the door's depth) come back as they were."""
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config(name, PRESETS[name].config, RunConfig())
    assert folder.read_config()[1] == PRESETS[name].config


def test_a_config_saved_with_the_flat_env_section_still_reads(tmp_path):
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config("toy-hrl4in-quick", PRESETS["toy-hrl4in-quick"].config, RunConfig())
    data = yaml.safe_load(folder.config_path.read_text())
    env = data["train"]["env"]
    env.update(env.pop("toy"))  # the toy's options directly under env, no door section
    del env["door"], env["shaping_per_cell"]  # then the per-cell shaping was `shaped_reward`
    env["shaped_reward"] = True
    folder.config_path.write_text(yaml.safe_dump(data))
    assert folder.read_config()[1] == PRESETS["toy-hrl4in-quick"].config


def test_a_config_saved_before_the_per_cell_shaping_had_its_name_keeps_its_rewards(tmp_path):
    """`shaped_reward: true` without a `shaping_per_cell` meant 0.1 per cell, not Δφ/φ0."""
    folder = RunFolder(tmp_path / "run").create()
    preset = PRESETS["toy-hrl4in-quick"].config
    folder.write_config("toy-hrl4in-quick", preset, RunConfig())
    data = yaml.safe_load(folder.config_path.read_text())
    toy = data["train"]["env"]["toy"]
    del toy["shaping_per_cell"]
    toy["shaped_reward"] = True
    folder.config_path.write_text(yaml.safe_dump(data))
    assert folder.read_config()[1] == preset
    authors = dataclasses.replace(preset.env.toy, shaped_reward=True, shaping_per_cell=0.0)
    config = dataclasses.replace(preset, env=dataclasses.replace(preset.env, toy=authors))
    folder.write_config("toy-hrl4in-quick", config, RunConfig())  # today's names: as saved
    assert folder.read_config()[1] == config


def test_a_folder_holding_a_checkpoint_is_not_reused(tmp_path):
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config("toy-ppo", CONFIG, RunConfig())
    (folder.checkpoints_path / "3").mkdir(parents=True)
    with pytest.raises(ValueError, match="^run_dir: .* already holds a run; pass --resume"):
        RunFolder(tmp_path / "run").create()


def test_a_run_that_never_committed_a_checkpoint_starts_over_in_its_folder(tmp_path):
    """Regression: a run that died in its first chunk (or past a failed first save) left a
    folder that every later attempt refused."""
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config("toy-ppo", CONFIG, RunConfig())
    folder.metrics_path.write_text('{"update": 3}\n{"upd')
    (folder.path / "tb").mkdir()
    (folder.path / "tb" / "events.out.tfevents.1").write_text("x")
    (folder.checkpoints_path / "3.orbax-checkpoint-tmp").mkdir(parents=True)
    again = RunFolder(tmp_path / "run").create()
    assert sorted(p.name for p in again.path.iterdir()) == ["config.yaml", "run.lock"]


def test_a_run_dir_that_is_a_file_or_under_one_is_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match=r"^run_dir: .*file is a file; expected a folder$"):
        RunFolder(tmp_path / "file").create()
    with pytest.raises(
        ValueError, match=r"^run_dir: cannot create .*file/run \(Not a directory\)$"
    ):
        RunFolder(tmp_path / "file" / "run").create()


def test_a_folder_locked_by_another_trainer_is_one_line_and_left_alone(tmp_path):
    folder = RunFolder(tmp_path / "run").create()
    folder.write_config("toy-ppo", CONFIG, RunConfig())
    folder.unlock()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(folder.lock_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ValueError) as error:
            RunFolder(tmp_path / "run").create()
        assert str(error.value) == (
            f"run_dir: {folder.path} is in use by a running trainer (pid {holder.pid}); "
            f"wait for it to end or stop it first"
        )
        assert folder.config_path.is_file()
    finally:
        holder.communicate("")  # lets it exit, and the kernel drop its lock
    RunFolder(tmp_path / "run").create()  # free again


HOLD_LOCK = """
import fcntl, os, sys
f = open(sys.argv[1], "a+")
fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
f.truncate(0); f.write(f"pid {os.getpid()}\\n"); f.flush()
print("locked", flush=True)
sys.stdin.read()
"""


def test_unreadable_or_missing_config_is_a_one_line_error(tmp_path):
    with pytest.raises(ValueError, match="^resume: .*config.yaml not found"):
        RunFolder(tmp_path / "nothing").read_config()
    folder = RunFolder(tmp_path / "run").create()
    folder.config_path.write_text("train: {bogus: 1}\nrun: {}\npreset: x\n")
    with pytest.raises(ValueError, match="^resume: cannot read .*bogus: not a field"):
        folder.read_config()


def test_differing_fields_are_named_with_dots():
    other = dataclasses.replace(CONFIG, ppo=PPOConfig(lr=1e-4), seed=2)
    assert config_io.differing_fields(CONFIG, other) == [
        ("ppo.lr", 3e-4, 1e-4),
        ("seed", 0, 2),
    ]


def test_resume_accepts_budget_and_chunking_changes_only(tmp_path):
    longer = dataclasses.replace(CONFIG, total_env_steps=5_000_000, chunk_updates=7)
    check_resumable(CONFIG, longer, tmp_path)
    changed = dataclasses.replace(longer, num_seeds=2, network=NetworkConfig(gru_size=64))
    with pytest.raises(ValueError) as err:
        check_resumable(CONFIG, changed, tmp_path)
    message = str(err.value)
    assert message.startswith("resume: the config differs from")
    assert "network.gru_size (32 → 64)" in message and "num_seeds (3 → 2)" in message
    assert "total_env_steps" not in message.split(";")[0] and "\n" not in message


def test_run_config_validation_names_the_field():
    with pytest.raises(ValueError, match="^checkpoint_every: expected a positive integer"):
        RunConfig(checkpoint_every=0).validate()
    with pytest.raises(ValueError, match="^progress: expected one of bar, lines, off"):
        RunConfig(progress="loud").validate()  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^stop_after_updates: expected a positive integer"):
        RunConfig(stop_after_updates=0).validate()
