"""A damaged checkpoint: the CLIs print their one-line error and none of orbax's echoes."""

from __future__ import annotations

import asyncio
import logging
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import background
import numpy as np

from hrl4in_jax.run import restore_echoes

# GRU 32: arrays of more than orbax's 1 KiB inline limit, each a chunk read of its own
SMALL = ["toy-quick", "--num-envs", "4", "--num-steps", "8", "--network.hidden-size", "32",
         "--network.gru-size", "32", "--ppo.num-minibatches", "2", "--ppo.update-epochs", "1",
         "--total-env-steps", "32", "--chunk-updates", "1", "--progress", "off",
         "--no-log-tensorboard"]  # fmt: skip


def _module(name: str, *args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", f"hrl4in_jax.{name}", *args]
    return background.run(command, 300, env=background.package_flags_env())


@background.job
def damaged_run(folder: Path) -> dict[str, subprocess.CompletedProcess]:
    """One update's run, its checkpoint's chunks overwritten, then evaluated and resumed."""
    run_dir = folder / "run"
    made = _module("train", *SMALL, "--run-dir", str(run_dir))
    if made.returncode:
        return dict(made=made)
    rng = np.random.default_rng(0)
    for path in (run_dir / "checkpoints").rglob("*"):
        if path.is_file() and path.parent.name == "d":
            path.write_bytes(rng.bytes(path.stat().st_size))
    return dict(
        made=made,
        evaluate=_module("evaluate", str(run_dir), "--out", str(folder / "eval.json")),
        resume=_module("train", "--resume", str(run_dir), "--total-env-steps", "64"),
    )


def test_a_damaged_checkpoint_gives_only_the_error_line():
    """Without the filters (orbax 0.11, Python 3.11), 7 lines of tracebacks followed the error."""
    runs = damaged_run.result()
    assert runs["made"].returncode == 0, runs["made"].stderr[-2000:]
    for name in ("evaluate", "resume"):
        run = runs[name]
        lines = run.stderr.strip().splitlines()
        assert run.returncode == 2 and len(lines) == 1, (name, lines[:20])
        assert lines[0].startswith("error: ") and "cannot be restored" in lines[0], lines[0]


def call_soon_threadsafe(error):  # named like asyncio's, which raises on a closed loop
    raise error


def somewhere_else(error):
    raise error


async def _read_array_index_and_device_put(error=None):  # named like orbax's read
    if error is not None:
        raise error


def _raised(error: BaseException, where) -> BaseException:
    try:
        where(error)
    except BaseException as e:
        return e
    raise AssertionError(f"{where.__name__} did not raise")


def _unraisable(error: BaseException | None = None, target: object = None) -> SimpleNamespace:
    tb = None if error is None else error.__traceback__
    return SimpleNamespace(exc_type=type(error), exc_value=error, exc_traceback=tb, object=target)


def _lost(error: BaseException) -> logging.LogRecord:
    info = (type(error), error, error.__traceback__)
    return logging.LogRecord("asyncio", 40, "", 0, "Task exception was never retrieved", (), info)


def test_only_the_echoes_of_reads_are_dropped(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    monkeypatch.setattr(restore_echoes.warnings, "filterwarnings", lambda *args: None)
    logger = logging.getLogger("asyncio")
    monkeypatch.setattr(logger, "filters", [])
    restore_echoes.drop_failed_restore_echoes()

    closed = RuntimeError("Event loop is closed")
    unfinished_read, other_coroutine = _read_array_index_and_device_put(), asyncio.sleep(0)
    dropped = [
        _unraisable(_raised(closed, call_soon_threadsafe)),
        _unraisable(target=unfinished_read),
    ]
    kept = [
        _unraisable(_raised(RuntimeError("Event loop is closed"), somewhere_else)),
        _unraisable(_raised(ValueError("boom"), call_soon_threadsafe)),
        _unraisable(target=other_coroutine),
    ]
    for unraisable in dropped + kept:
        sys.unraisablehook(unraisable)
    assert seen == kept
    unfinished_read.close()
    other_coroutine.close()

    read_error = _raised(
        ValueError("Error reading"), lambda e: asyncio.run(_read_array_index_and_device_put(e))
    )
    assert not logger.filter(_lost(read_error))
    assert logger.filter(_lost(_raised(ValueError("Error reading"), somewhere_else)))
