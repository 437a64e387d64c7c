"""Per-chunk metrics: reduced per seed, appended to `metrics.jsonl` and to TensorBoard.

A learner returns one flat dict of scalars per update; a chunk stacks them to `[N seeds, K]`.
Reduction over the K updates of a chunk, per seed:
- `episodes` is summed; the counters `env_steps` and `update` take the last value;
- finished-episode statistics (`success` and every `episode_*` key) are averaged over episodes,
  weighting each update by its `episodes` count (null for a seed that finished none);
- everything else (losses, entropy, KL, lr, ...) is averaged over updates.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from tensorboardX import SummaryWriter

from hrl4in_jax.run.run_folder import write_atomic


def is_episode_metric(name: str) -> bool:
    return name == "success" or name.startswith("episode_")


def reduce_chunk(stacked: dict[str, np.ndarray]) -> dict[str, list[float | None]]:
    """Per-seed reduction of a chunk's stacked metrics (leaves `[N, K]`), JSON-ready."""
    episodes = np.asarray(stacked.get("episodes", 0.0), np.float64)
    out = {}
    for name, values in stacked.items():
        v = np.asarray(values, np.float64)  # [N, K]
        if name == "episodes":
            seeds = v.sum(axis=1)
        elif name in ("env_steps", "update"):
            seeds = v[:, -1]
        elif is_episode_metric(name) and "episodes" in stacked:
            total = episodes.sum(axis=1)
            weighted = np.where(episodes > 0, v, 0.0) * episodes
            with np.errstate(invalid="ignore", divide="ignore"):
                seeds = np.where(total > 0, weighted.sum(axis=1) / total, np.nan)
        else:
            seeds = v.mean(axis=1)
        out[name] = [float(x) if math.isfinite(x) else None for x in seeds]
    return out


def seed_mean(values: list[float | None]) -> float:
    """Mean over the seeds that have a value; NaN when none has."""
    present = [v for v in values if v is not None]
    return sum(present) / len(present) if present else math.nan


class MetricsLog:
    """Appends one JSON line per chunk to `metrics.jsonl`, and the same scalars to TensorBoard.

    Resuming from update `resume_update` first drops lines (and TensorBoard events) written
    after that checkpoint, so the log describes one trajectory.
    """

    def __init__(
        self,
        run_dir: Path,
        tensorboard: bool,
        resume_update: int | None = None,
        resume_env_steps: int | None = None,
    ):
        self.path = Path(run_dir) / "metrics.jsonl"
        if resume_update is not None:
            truncate_after(self.path, resume_update)
        self._file = self.path.open("a")
        purge = None if resume_env_steps is None else resume_env_steps + 1
        self._tb = (
            SummaryWriter(str(Path(run_dir) / "tb"), purge_step=purge) if tensorboard else None
        )

    def write(self, record: dict[str, Any]) -> None:
        """`record` holds `update`, `env_steps`, scalars and per-seed lists (one line of JSON)."""
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
        if self._tb is None:
            return
        step = int(record["env_steps"])
        for name, value in record.items():
            if name in ("update", "env_steps"):
                continue
            if isinstance(value, list):
                self._add(name, seed_mean(value), step)
                if len(value) > 1:
                    for i, v in enumerate(value):
                        self._add(f"{name}/seed{i}", v, step)
            else:
                self._add(f"perf/{name}", value, step)
        self._tb.flush()

    def _add(self, tag: str, value: float | None, step: int) -> None:
        if value is not None and math.isfinite(value):
            self._tb.add_scalar(tag, value, step)

    def close(self) -> None:
        self._file.close()
        if self._tb is not None:
            self._tb.close()


class NullLog:
    """What processes other than process 0 log: nothing."""

    def write(self, record: dict[str, Any]) -> None:
        del record

    def close(self) -> None:
        pass


def read_records(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def truncate_after(path: Path, update: int) -> None:
    """Rewrites `path` without the records past `update` (atomically, through a temp file)."""
    kept = [r for r in read_records(path) if r["update"] <= update]
    write_atomic(path, "".join(json.dumps(r) + "\n" for r in kept))
