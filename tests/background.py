"""Checks that only wait on child processes, run in a thread beside the in-process tests.

The suite's time goes to XLA compiles, which mostly keep one of CI's two cores busy; a check
whose work is in child processes (fresh interpreters, the CLI, `jax.distributed` pairs, pip) can
use the other. A test module declares such a check with `@job`, and its test reads the outcome
with `the_check.result()`. When collection ends, `tests/conftest.py` moves the tests that name a
job to the end of the session, module by module in reverse order, and starts their jobs in a
lane thread, one at a time in collection order. A test that reads a job the lane has not started
runs it itself, so once the in-process tests are done the session's thread works through the
jobs from the last while the lane works from the first. Child processes are started with
`spawn`/`run`, so the session's end kills any that are still running.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from hrl4in_jax import xla_flags

_lock = threading.Lock()
_children: set[subprocess.Popen] = set()
_stopped = threading.Event()
_root: list[Path] = []  # the session's folder for the jobs' files, made on first use
durations: dict[str, float] = {}  # wall-clock seconds of each finished job, by its name


class Job:
    """A check `fn(folder) -> outcome`, with a folder of its own, that may run before its test."""

    def __init__(self, fn: Callable[[Path], Any]):
        self.fn = fn
        self._future: Future = Future()
        self._claimed = False  # by the lane or by a test's thread: whoever runs it

    def result(self) -> Any:
        """The check's outcome, or its exception raised again; runs it now if not started."""
        self._run_unless_claimed()
        return self._future.result()

    def _run_unless_claimed(self) -> None:
        with _lock:
            if self._claimed or _stopped.is_set():
                return
            self._claimed = True
        start = time.perf_counter()
        self._future.set_running_or_notify_cancel()
        try:
            self._future.set_result(self.fn(Path(tempfile.mkdtemp(dir=_folder()))))
        except BaseException as e:  # handed to the test that reads the result
            self._future.set_exception(e)
        name = f"{self.fn.__module__}.{self.fn.__name__}"
        durations[name] = time.perf_counter() - start


def job(fn: Callable[[Path], Any]) -> Job:
    """Declares `fn(folder)` a background check."""
    return Job(fn)


def jobs_named_by(test: Callable) -> list[Job]:
    """The jobs that a test function refers to by a global name."""
    code = getattr(test, "__code__", None)
    found = (test.__globals__.get(name) for name in (code.co_names if code else ()))
    return [j for j in found if isinstance(j, Job)]


def start(jobs: Iterable[Job]) -> None:
    """Runs `jobs` one after another in a daemon thread, skipping those a test has claimed."""
    queue = list({id(j): j for j in jobs}.values())
    if queue:
        lane = threading.Thread(target=lambda: [j._run_unless_claimed() for j in queue])
        lane.daemon = True
        lane.start()


def stop() -> None:
    """Starts no further job or child, kills the running children, removes the jobs' files."""
    with _lock:
        _stopped.set()
        children = list(_children)
    for process in children:
        process.kill()
        process.wait()
    for folder in _root:
        shutil.rmtree(folder, ignore_errors=True)


def _folder() -> Path:
    with _lock:
        if not _root:
            _root.append(Path(tempfile.mkdtemp(prefix="hrl4in-test-jobs-")))
        return _root[0]


def spawn(args: list[str], **kwargs) -> subprocess.Popen:
    """Starts a child process with text pipes; the session's end kills it if still running."""
    with _lock:
        if _stopped.is_set():
            raise RuntimeError("the test session has ended")
        process = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs
        )
        _children.add(process)
    return process


def finish(process: subprocess.Popen, timeout_s: float) -> subprocess.CompletedProcess:
    """Waits for a spawned process and its output; kills it and raises after `timeout_s`."""
    try:
        out, err = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        raise
    finally:
        with _lock:
            _children.discard(process)
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


def run(args: list[str], timeout_s: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """`spawn`, then `finish`."""
    return finish(spawn(args, **kwargs), timeout_s)


def package_flags_env(flags: str = "") -> dict[str, str]:
    """This environment on the CPU whose XLA flags are `flags` and those the package's entry
    points set (`xla_flags.with_package_flags`), whatever this process has."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return dict(env, JAX_PLATFORMS="cpu", XLA_FLAGS=xla_flags.with_package_flags(flags))


def fresh_python(script: str, timeout_s: float = 300) -> subprocess.CompletedProcess:
    """Runs a script in a new CPU process whose only XLA flags are those the package sets."""
    return run([sys.executable, "-c", script], timeout_s, env=package_flags_env())
