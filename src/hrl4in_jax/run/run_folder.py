"""The run folder: resolved config, metrics, TensorBoard events, checkpoints and the summary.

<run_dir>/config.yaml     preset name, train config and run options (rewritten on resume)
<run_dir>/metrics.jsonl   one line per chunk
<run_dir>/tb/             TensorBoard events
<run_dir>/checkpoints/    orbax checkpoints, one folder per saved update
<run_dir>/summary.json    the final summary
<run_dir>/run.lock        held (flock) by the process training in the folder

A folder whose run never committed a checkpoint (it died in its first chunks) holds nothing
that a restart would not redo: a new run may start over there, and `--resume` starts it at
update 0. Every failure to create or write the folder is a one-line ValueError naming the path.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
from pathlib import Path
from typing import Any

import yaml

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.run import config_io
from hrl4in_jax.run.run_config import RunConfig

MANAGED_FILES = ("config.yaml", "metrics.jsonl", "summary.json", "run.lock", "tb", "checkpoints")
"""What a run folder holds of its own (the names above), which nothing else may write."""

_LOCKS: dict[Path, int] = {}
"""The run folders this process has locked (one lock per folder and process)."""

RESUMABLE_FIELDS = ("total_env_steps", "chunk_updates")
"""Train fields a resumed run may change: the budget (to extend a run) and the chunking (which
does not change the trajectory). With `ppo.anneal_lr` a new budget changes the LR schedule from
the resume point on. Every other train field must match; run options may all change."""


class RunFolder:
    """Paths and files of one run folder; `field` names the option it came from in errors."""

    def __init__(self, path: str | Path, field: str = "run_dir"):
        self.path = Path(path)
        self.field = field
        self.config_path = self.path / "config.yaml"
        self.metrics_path = self.path / "metrics.jsonl"
        self.summary_path = self.path / "summary.json"
        self.checkpoints_path = self.path / "checkpoints"
        self.lock_path = self.path / "run.lock"

    def create(self) -> RunFolder:
        """Makes the folder for a new run and locks it; a folder whose run never committed a
        checkpoint is cleared to start over, one holding checkpoints is an error."""
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(f"{self.field}: {self.path} is a file; expected a folder")
        if self.has_checkpoints():
            raise ValueError(
                f"{self.field}: {self.path} already holds a run; pass --resume {self.path} "
                f"to continue it, or choose another --run-dir"
            )
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"{self.field}: cannot create {self.path} ({_why(e)})") from None
        self.lock()
        if self.config_path.exists():
            self.clear_unstarted()
        return self

    def checkpoint_steps(self) -> list[int]:
        """The updates of the committed checkpoints, read from the folder (orbax renames a
        step's folder to its number once complete; unfinished ones keep a temporary name)."""
        try:
            found = [p for p in self.checkpoints_path.iterdir() if p.name.isdigit() and p.is_dir()]
        except (FileNotFoundError, NotADirectoryError):
            return []
        return sorted(int(p.name) for p in found)

    def has_checkpoints(self) -> bool:
        """Whether a checkpoint was ever committed here."""
        return bool(self.checkpoint_steps())

    def clear_unstarted(self) -> None:
        """Removes what a run without a committed checkpoint left: its log, events, summary and
        unfinished checkpoints, nothing a restart would not redo."""
        if self.has_checkpoints():
            raise ValueError(f"{self.field}: {self.path} holds checkpoints; not clearing it")
        try:
            for path in (self.metrics_path, self.summary_path):
                path.unlink(missing_ok=True)
            for folder in (self.path / "tb", self.checkpoints_path):
                if folder.exists():
                    shutil.rmtree(folder)
        except OSError as e:
            raise ValueError(
                f"{self.field}: cannot clear {self.path} to start over ({_why(e)})"
            ) from None

    def lock(self) -> None:
        """Holds `run.lock` while this process lives: another process training in the folder (a
        repeated command, a concurrent --resume) is a one-line error, not two runs overwriting
        each other. The kernel drops the lock when the process dies, even by kill -9."""
        key = self.path.resolve()
        if key in _LOCKS:
            return
        try:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise ValueError(f"{self.field}: cannot write in {self.path} ({_why(e)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 100, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise ValueError(
                f"{self.field}: {self.path} is in use by a running trainer ({holder}); wait for "
                f"it to end or stop it first"
            ) from None
        with contextlib.suppress(OSError):  # who holds it, for that message (a full disk may not)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}\n".encode(), 0)
        _LOCKS[key] = fd

    def unlock(self) -> None:
        fd = _LOCKS.pop(self.path.resolve(), None)
        if fd is not None:
            os.close(fd)

    def write_config(self, preset: str, train: TrainConfig, run: RunConfig) -> None:
        data = {
            "preset": preset,
            "train": config_io.to_dict(train),
            "run": config_io.to_dict(run),
        }
        try:
            write_atomic(self.config_path, yaml.safe_dump(data, sort_keys=False))
        except OSError as e:
            raise ValueError(f"{self.field}: cannot write {self.config_path} ({_why(e)})") from None

    def read_config(self) -> tuple[str, TrainConfig, RunConfig]:
        """`(preset, train, run)` as saved; a missing or unreadable file is a one-line error."""
        if not self.config_path.is_file():
            raise ValueError(f"resume: {self.config_path} not found; is {self.path} a run folder?")
        try:
            data = yaml.safe_load(self.config_path.read_text())
            saved = _with_per_cell_shaping(_with_env_sections(data["train"]))
            train = config_io.from_dict(TrainConfig, saved)
            run = config_io.from_dict(RunConfig, data["run"])
            return str(data["preset"]), train, run
        except (yaml.YAMLError, KeyError, TypeError, ValueError) as e:
            reason = (str(e).strip().splitlines() or [""])[0]
            raise ValueError(f"resume: cannot read {self.config_path} ({reason})") from e

    def write_summary(self, summary: dict[str, Any]) -> None:
        write_atomic(self.summary_path, json.dumps(summary, indent=2) + "\n")


_FLAT_TOY_FIELDS = ("max_steps", "global_map", "shaped_reward", "start_radius")


def _with_env_sections(train: dict[str, Any]) -> dict[str, Any]:
    """A saved train config with the toy's options in `env.toy`: run folders written before
    each env had its own section kept them directly in `env`."""
    env = dict(train.get("env", {}))
    flat = {k: env.pop(k) for k in _FLAT_TOY_FIELDS if k in env}
    if not flat:
        return train
    env["toy"] = {**env.get("toy", {}), **flat}
    return {**train, "env": env}


_OLD_SHAPED_REWARD_PER_CELL = 0.1


def _with_per_cell_shaping(train: dict[str, Any]) -> dict[str, Any]:
    """A saved train config with the toy's shaping under today's names: before
    `env.toy.shaping_per_cell` existed, `shaped_reward: true` meant our 0.1 per cell of
    progress, the shaping that name now gives to the authors' form (Δφ/φ0)."""
    toy = train.get("env", {}).get("toy", {})
    if "shaping_per_cell" in toy or not toy.get("shaped_reward"):
        return train
    toy = {**toy, "shaped_reward": False, "shaping_per_cell": _OLD_SHAPED_REWARD_PER_CELL}
    return {**train, "env": {**train["env"], "toy": toy}}


def _why(error: OSError) -> str:
    return error.strerror or type(error).__name__


def write_atomic(path: Path, data: str | bytes) -> None:
    """Writes text or bytes through a temporary file and a rename, so a crash never leaves half
    a file."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data) if isinstance(data, bytes) else tmp.write_text(data)
        tmp.replace(path)
    except OSError:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temp file behind
        raise


def check_resumable(saved: TrainConfig, new: TrainConfig, run_dir: Path) -> None:
    """Raises a one-line ValueError listing the fields where `new` may not differ from `saved`."""
    diffs = [d for d in config_io.differing_fields(saved, new) if d[0] not in RESUMABLE_FIELDS]
    if diffs:
        listed = ", ".join(f"{name} ({old!r} → {value!r})" for name, old, value in diffs)
        raise ValueError(
            f"resume: the config differs from {run_dir / 'config.yaml'} in {listed}; "
            f"only {', '.join(RESUMABLE_FIELDS)} and run options may change"
        )
