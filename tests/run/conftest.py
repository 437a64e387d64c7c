"""Starts the multi-device check's subprocess as soon as collection finds its tests, so that its
compilations run beside the rest of the suite (CI has two cores) instead of after it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("multidevice_main.py")
LIMIT_S = 540
_job: dict = {}


def _start() -> None:
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4")
    env["JAX_PLATFORMS"] = "cpu"
    # Files rather than pipes, which a chatty child could fill; closed at the session's end.
    out, err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")  # noqa: SIM115
    process = subprocess.Popen([sys.executable, str(SCRIPT)], env=env, stdout=out, stderr=err)
    _job.update(process=process, out=out, err=err)


def pytest_collection_modifyitems(session, config, items):
    if any(Path(str(item.fspath)).name == "test_multidevice.py" for item in items):
        _start()


def pytest_sessionfinish(session, exitstatus):
    process = _job.get("process")
    if process is not None and process.poll() is None:
        process.kill()
        process.wait()
    for name in ("out", "err"):
        if name in _job:
            _job[name].close()


@pytest.fixture(scope="session")
def multidevice_report() -> dict:
    """The JSON report of `multidevice_main.py` (4 forced CPU devices)."""
    if not _job:
        _start()
    process = _job["process"]
    try:
        process.wait(timeout=LIMIT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        pytest.fail(f"{SCRIPT.name} did not finish within {LIMIT_S} s")
    _job["out"].seek(0)
    _job["err"].seek(0)
    out, err = _job["out"].read(), _job["err"].read()
    assert process.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])
