"""Two `jax.distributed` processes on localhost CPU train like one process with the same batch.

Each process of the pair has one CPU device; together they split the env batch over a mesh of
2 (cross-process all-reduces through gloo). The processes run as background jobs
(`tests/background.py`), each with a time limit, and are killed at the session's end whatever
happens.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import background
import numpy as np
import pytest

from hrl4in_jax.run import distributed
from hrl4in_jax.run.run_config import DistributedConfig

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


def test_the_coordinator_binds_to_its_own_address_unless_told_otherwise(monkeypatch):
    monkeypatch.delenv("JAX_COORDINATOR_BIND_ADDRESS", raising=False)
    loopback = DistributedConfig(coordinator_address="127.0.0.1:8476")
    assert distributed.bind_address(loopback, loopback.coordinator_address) == "127.0.0.1:8476"
    wide = DistributedConfig(coordinator_address="127.0.0.1:8476", bind_address="0.0.0.0:8476")
    assert distributed.bind_address(wide, wide.coordinator_address) == "0.0.0.0:8476"
    monkeypatch.setenv("JAX_COORDINATOR_BIND_ADDRESS", "[::1]:8476")
    assert distributed.bind_address(loopback, loopback.coordinator_address) == "[::1]:8476"
    assert distributed.bind_address(DistributedConfig(auto=True), None) == "[::1]:8476"
    monkeypatch.delenv("JAX_COORDINATOR_BIND_ADDRESS")
    assert distributed.bind_address(DistributedConfig(auto=True), None) is None  # jax's default
    with pytest.raises(ValueError, match=r"^distributed.bind_address: expected host:port, got"):
        DistributedConfig(bind_address="8476").validate()


def test_a_bind_address_not_of_this_host_is_one_line_not_a_segfault():
    """jaxlib's coordinator service crashes the process when it cannot bind (SIGSEGV)."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(ValueError) as error:
            distributed._check_can_listen(f"127.0.0.1:{port}")
    assert str(error.value).startswith(
        f"distributed.bind_address: process 0 cannot listen at 127.0.0.1:{port} (Address "
    )
    with pytest.raises(ValueError, match=r"cannot listen at 198.51.100.7:1 \(Cannot assign"):
        distributed._check_can_listen("198.51.100.7:1")  # TEST-NET-2: not this host


def other_addresses() -> list[str]:
    """This machine's IPv4 addresses that are not loopback (from the routing table's view)."""
    found = set()
    for target in ("192.0.2.1", "198.51.100.1", "10.255.255.255"):  # never sent: UDP connect
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, contextlib.suppress(OSError):
            s.connect((target, 9))
            found.add(s.getsockname()[0])
    with contextlib.suppress(OSError):
        named = socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)
        found.update(a[4][0] for a in named)
    return sorted(a for a in found if not a.startswith("127.") and a != "0.0.0.0")


def listening_addresses(port: int) -> list[str]:
    """Local addresses (hex, as the kernel lists them) of the sockets listening on `port`."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(OSError), open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                if state == "0A" and int(local.rsplit(":", 1)[1], 16) == port:
                    out.append(local.rsplit(":", 1)[0])
    return out


@background.job
def loopback_coordinator(folder: Path) -> tuple[int, list[str], dict[str, str]]:
    """Process 0 of a pair on 127.0.0.1 whose partner never comes: where does it listen?"""
    del folder
    port = free_port()
    script = (
        "from hrl4in_jax.run import distributed\n"
        "from hrl4in_jax.run.run_config import DistributedConfig\n"
        f"distributed.initialize(DistributedConfig(coordinator_address='127.0.0.1:{port}', "
        "num_processes=2, process_id=0, timeout_s=60))\n"
    )
    env = {k: v for k, v in background.package_flags_env().items() if "BIND_ADDRESS" not in k}
    process = background.spawn([sys.executable, "-c", script], env=env)
    try:
        while process.poll() is None:  # until the coordinator accepts on loopback
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 1):
                break
            time.sleep(0.2)
        listening = listening_addresses(port)
        reached = {}
        for address in other_addresses():
            try:
                with socket.create_connection((address, port), timeout=2):
                    reached[address] = "connected"
            except OSError as e:
                reached[address] = e.strerror or type(e).__name__
    finally:
        process.kill()
        background.finish(process, 60)
    return port, listening, reached


def test_a_loopback_coordinator_is_not_reachable_on_the_other_addresses():
    """Regression: jax binds the coordinator to every interface ([::]:port) by default."""
    port, listening, reached = loopback_coordinator.result()
    loopback = {"0100007F", "0000000000000000FFFF00000100007F"}  # 127.0.0.1, ::ffff:127.0.0.1
    if os.path.exists("/proc/net/tcp"):
        assert listening and set(listening) <= loopback, listening
    if not reached:
        pytest.skip("this machine has no address besides loopback to try")
    assert all(why != "connected" for why in reached.values()), reached
