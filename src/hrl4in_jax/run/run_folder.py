"""The run folder: resolved config, metrics, TensorBoard events, checkpoints and the summary.

<run_dir>/config.yaml     preset name, train config and run options (rewritten on resume)
<run_dir>/metrics.jsonl   one line per chunk
<run_dir>/tb/             TensorBoard events
<run_dir>/checkpoints/    orbax checkpoints, one folder per saved update
<run_dir>/summary.json    the final summary
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.run import config_io
from hrl4in_jax.run.run_config import RunConfig

RESUMABLE_FIELDS = ("total_env_steps", "chunk_updates")
"""Train fields a resumed run may change: the budget (to extend a run) and the chunking (which
does not change the trajectory). With `ppo.anneal_lr` a new budget changes the LR schedule from
the resume point on. Every other train field must match; run options may all change."""


class RunFolder:
    """Paths and files of one run folder."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.config_path = self.path / "config.yaml"
        self.metrics_path = self.path / "metrics.jsonl"
        self.summary_path = self.path / "summary.json"
        self.checkpoints_path = self.path / "checkpoints"

    def create(self) -> RunFolder:
        """Makes the folder for a new run; one that already holds a run is an error."""
        if self.config_path.exists() or self.checkpoints_path.exists():
            raise ValueError(
                f"run_dir: {self.path} already holds a run; pass --resume {self.path} "
                f"to continue it, or choose another --run-dir"
            )
        self.path.mkdir(parents=True, exist_ok=True)
        return self

    def write_config(self, preset: str, train: TrainConfig, run: RunConfig) -> None:
        data = {
            "preset": preset,
            "train": config_io.to_dict(train),
            "run": config_io.to_dict(run),
        }
        write_atomic(self.config_path, yaml.safe_dump(data, sort_keys=False))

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


def write_atomic(path: Path, text: str) -> None:
    """Writes through a temporary file and a rename, so a crash never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def check_resumable(saved: TrainConfig, new: TrainConfig, run_dir: Path) -> None:
    """Raises a one-line ValueError listing the fields where `new` may not differ from `saved`."""
    diffs = [d for d in config_io.differing_fields(saved, new) if d[0] not in RESUMABLE_FIELDS]
    if diffs:
        listed = ", ".join(f"{name} ({old!r} → {value!r})" for name, old, value in diffs)
        raise ValueError(
            f"resume: the config differs from {run_dir / 'config.yaml'} in {listed}; "
            f"only {', '.join(RESUMABLE_FIELDS)} and run options may change"
        )
