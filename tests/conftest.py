"""Shared test fixtures: paths to the shared reference data, and fresh Python processes."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.fail(f"shared/ not found beside the repository at {SHARED}")
    return SHARED


@pytest.fixture(scope="session")
def fresh_python():
    """Runs a script in a new CPU process whose only XLA flags are those the package sets."""

    def run(script: str, timeout_s: float = 300) -> subprocess.CompletedProcess:
        env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
        return subprocess.run(
            [sys.executable, "-c", script],
            env=dict(env, JAX_PLATFORMS="cpu"),
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )

    return run
