"""Per-chunk metrics: reduced per seed, appended to `metrics.jsonl` and to TensorBoard.

A learner returns one flat dict of scalars per update; a chunk stacks them to `[N seeds, K]`.
Reduction over the K updates of a chunk, per seed:
- `episodes` is summed; the counters `env_steps` and `update`, and `param_max_abs` (the
  chunk's end), take the last value;
- finished-episode statistics (`success` and every `episode_*` key) are averaged over episodes,
  weighting each update by its `episodes` count (null for a seed that finished none);
- everything else (losses, entropy, KL, lr, ...) is averaged over updates.

A crash or a full disk can leave the last line torn: readers leave it out, and a resume drops it
with the lines past its checkpoint. A damaged line before those is a one-line `MetricsLogError`
naming the file and the line.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hrl4in_jax.run.run_folder import write_atomic
from hrl4in_jax.run.tensorboard import ScalarEvents


class MetricsLogError(ValueError):
    """A line of `metrics.jsonl` is damaged; the message names the file and the line."""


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
        elif name in ("env_steps", "update", "param_max_abs"):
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
        self._tb = ScalarEvents(Path(run_dir) / "tb", purge_step=purge) if tensorboard else None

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
    """Every record of a `metrics.jsonl`, without a torn last line; a damaged line before it is a
    `MetricsLogError`."""
    lines = _parsed_lines(path)
    if lines and lines[-1][1] is None:
        lines = lines[:-1]
    _raise_if_damaged(path, lines, "")
    return [record for _, record, _ in lines]


def records_upto(path: Path, update: int) -> list[dict[str, Any]]:
    """The whole records at or before `update`, passing over damaged lines."""
    return [r for _, r, _ in _parsed_lines(path) if r is not None and r["update"] <= update]


def truncate_after(path: Path, update: int) -> None:
    """Rewrites `path` without the records past `update` (atomically, through a temp file).

    Damaged lines after the last record kept (a torn line of a crash) go with the records past
    `update`; one before it is a `MetricsLogError`, and the file stays as it was.
    """
    lines = _parsed_lines(path)
    kept_upto = max(
        (i for i, (_, r, _) in enumerate(lines) if r is not None and r["update"] <= update),
        default=-1,
    )
    _raise_if_damaged(path, lines[: kept_upto + 1], f" before the record of update {update}")
    kept = [r for _, r, _ in lines[: kept_upto + 1] if r["update"] <= update]
    write_atomic(path, "".join(json.dumps(r) + "\n" for r in kept))


def _parsed_lines(path: Path) -> list[tuple[int, dict[str, Any] | None, str]]:
    """`(line number, record or None, why not)` of each non-blank line; [] without a file."""
    if not path.exists():
        return []
    out = []
    for number, line in enumerate(path.read_bytes().split(b"\n"), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            if not isinstance(record, dict) or not isinstance(record.get("update"), int):
                raise ValueError("not a record with an integer update")
            out.append((number, record, ""))
        except ValueError as e:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
            reason = (str(e).splitlines() or [""])[0][:120]
            out.append((number, None, f"{type(e).__name__}: {reason}"))
    return out


def _raise_if_damaged(path: Path, lines: list, where: str) -> None:
    for number, record, reason in lines:
        if record is None:
            raise MetricsLogError(
                f"metrics_log: line {number} of {path} is damaged{where} ({reason}); "
                f"repair or delete that line"
            )
