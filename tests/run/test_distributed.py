"""Two `jax.distributed` processes on localhost CPU train like one process with the same batch.

Each process of the pair has one CPU device; together they split the env batch over a mesh of
2 (cross-process all-reduces through gloo). The processes run as background jobs
(`tests/background.py`), each with a time limit, and are killed at the session's end whatever
happens.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import background
import numpy as np

ARGS = [
    "toy-quick",
    "--network.hidden-size",
    "32",
    "--network.gru-size",
    "16",
    "--num-envs",
    "8",
    "--num-steps",
    "8",
    "--ppo.num-minibatches",
    "2",
    "--total-env-steps",
    "256",
    "--chunk-updates",
    "2",
    "--progress",
    "off",
    "--no-log-tensorboard",
]
LIMIT_S = 240


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(args: list[str]) -> subprocess.Popen:
    command = [sys.executable, "-m", "hrl4in_jax.train", *args]
    return background.spawn(command, env=background.package_flags_env())


def finish(processes: list[subprocess.Popen]) -> list[tuple[int, str, str]]:
    """Waits for all (at most LIMIT_S in total), then kills any still running."""
    deadline = time.monotonic() + LIMIT_S
    try:
        done = [background.finish(p, max(1.0, deadline - time.monotonic())) for p in processes]
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.wait()
    return [(d.returncode, d.stdout, d.stderr) for d in done]


def distributed_args(port: int, process_id: int, timeout_s: int = 60) -> list[str]:
    return [
        "--distributed.coordinator-address",
        f"127.0.0.1:{port}",
        "--distributed.num-processes",
        "2",
        "--distributed.process-id",
        str(process_id),
        "--distributed.timeout-s",
        str(timeout_s),
    ]


def last_record(run_dir: Path) -> dict:
    return json.loads((run_dir / "metrics.jsonl").read_text().splitlines()[-1])


@background.job
def pair_and_alone(folder: Path) -> tuple[Path, list[tuple[int, str, str]]]:
    port = free_port()
    pair = [
        start([*ARGS, "--run-dir", str(folder / "pair"), *distributed_args(port, i)])
        for i in (0, 1)
    ]
    return folder, finish([*pair, start([*ARGS, "--run-dir", str(folder / "alone")])])


def test_two_processes_train_like_one():
    folder, runs = pair_and_alone.result()
    (code0, out0, err0), (code1, out1, err1), (code, _, err) = runs
    assert code0 == 0 and code1 == 0 and code == 0, (err0[-2000:], err1[-2000:], err[-2000:])
    assert "complete: 256 env steps per seed" in out0
    assert "complete:" not in out1  # only process 0 reports
    pair_record, alone_record = last_record(folder / "pair"), last_record(folder / "alone")
    assert pair_record["update"] == alone_record["update"] == 4
    for name, value in alone_record.items():
        if isinstance(value, list) and value and value[0] is not None:
            np.testing.assert_allclose(pair_record[name], value, rtol=1e-5, atol=1e-6, err_msg=name)
    assert (folder / "pair" / "checkpoints" / "4").is_dir()


def timed_alone(folder: Path, process_id: int) -> tuple[float, tuple[int, str, str]]:
    """One process of a pair whose other never comes (3 s timeout), and its wall time."""
    started = time.monotonic()
    args = [*ARGS, "--run-dir", str(folder / "run"), *distributed_args(free_port(), process_id, 3)]
    (run,) = finish([start(args)])
    return time.monotonic() - started, run


@background.job
def worker_alone(folder: Path) -> tuple[float, tuple[int, str, str]]:
    return timed_alone(folder, 1)


@background.job
def coordinator_alone(folder: Path) -> tuple[float, tuple[int, str, str]]:
    return timed_alone(folder, 0)


def test_an_unreachable_coordinator_is_a_one_line_error_within_the_timeout():
    seconds, (code, _, err) = worker_alone.result()
    assert code == 2
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith("error: distributed.coordinator_address: nothing answered at 127.0.0.1:")
    )
    assert seconds < 60


def test_a_coordinator_left_alone_exits_after_the_timeout():
    """XLA ends process 0 itself (SIGABRT) when the others never come: no hang."""
    seconds, (code, _, err) = coordinator_alone.result()
    assert code != 0 and "DEADLINE_EXCEEDED" in err
    assert seconds < 60
