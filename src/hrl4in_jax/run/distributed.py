"""Joining the processes of a multi-process run through `jax.distributed` (before any device use).

Every process runs the same program on its own devices; together they form one mesh. Process 0
writes the run folder's files; checkpoints are written once per shard by orbax and restored by
all. On CPU the cross-process collectives go through gloo.

Process 0's coordinator listens where `coordinator_address` points (jax's own default is every
interface, `[::]:port`), or at `bind_address` when given: a loopback coordinator stays
unreachable from other machines. Under `auto` the address is JAX's to detect, so only an explicit
`bind_address` (or JAX_COORDINATOR_BIND_ADDRESS) narrows it.

Failures: a process other than 0 first waits (in Python) for the coordinator's port to accept
connections, so a wrong or unreachable address is a one-line error after `timeout_s`. Process 0
serves the coordinator; when the others do not all arrive within `timeout_s`, XLA itself ends
the process (SIGABRT, exit code 134, "DEADLINE_EXCEEDED" in its log): no hang either way.
"""

from __future__ import annotations

import os
import socket
import time

import jax
from jax.experimental import multihost_utils

from hrl4in_jax.run.run_config import DistributedConfig, split_host_port


def initialize(config: DistributedConfig) -> bool:
    """Joins the run's processes if `config` (or the environment) names them; False when alone.

    Raises a one-line ValueError when the fields are incomplete, or when the processes have not
    all met within `config.timeout_s`.
    """
    address = config.coordinator_address or os.environ.get("JAX_COORDINATOR_ADDRESS")
    num_processes = _int_or_env(config.num_processes, "JAX_NUM_PROCESSES")
    process_id = _int_or_env(config.process_id, "JAX_PROCESS_ID")
    given = {
        "coordinator_address": address,
        "num_processes": num_processes,
        "process_id": process_id,
    }
    if not config.auto and all(v is None for v in given.values()):
        return False
    missing = [name for name, v in given.items() if v is None]
    if not config.auto and missing:
        raise ValueError(
            f"distributed.{missing[0]}: expected a value (a multi-process run needs "
            f"coordinator_address, num_processes and process_id, or --distributed.auto)"
        )
    bind = bind_address(config, address)
    if bind is not None and process_id == 0:
        _check_can_listen(bind)
    if address is not None and process_id != 0:
        _wait_for_coordinator(address, config.timeout_s)
    try:
        jax.distributed.initialize(
            coordinator_address=address,
            num_processes=num_processes,
            process_id=process_id,
            initialization_timeout=config.timeout_s,
            coordinator_bind_address=bind,
        )
    except Exception as e:  # jax raises RuntimeError / XlaRuntimeError with long messages
        reason = (str(e).strip().splitlines() or [""])[0][:160]
        where = address or "the auto-detected coordinator"
        raise ValueError(
            f"distributed.coordinator_address: the processes did not all meet at {where} "
            f"within distributed.timeout_s={config.timeout_s} s ({type(e).__name__}: {reason})"
        ) from e
    return True


def bind_address(config: DistributedConfig, address: str | None) -> str | None:
    """Where process 0's coordinator listens: `bind_address`, JAX_COORDINATOR_BIND_ADDRESS, else
    the coordinator's own address; None (jax's every interface) only under `auto` without one."""
    field = "distributed.bind_address"
    bind = config.bind_address
    if bind is None and os.environ.get("JAX_COORDINATOR_BIND_ADDRESS"):
        bind, field = os.environ["JAX_COORDINATOR_BIND_ADDRESS"], "JAX_COORDINATOR_BIND_ADDRESS"
    if bind is None:
        bind, field = address, "distributed.coordinator_address"
    if bind is not None:
        split_host_port(bind, field)
    return bind


def is_primary() -> bool:
    """True on the process that writes logs and the run folder (process 0, or a lone one)."""
    return jax.process_index() == 0


def barrier(name: str) -> None:
    """Waits until every process has reached the barrier `name` (no-op for a lone process)."""
    if jax.process_count() > 1:
        multihost_utils.sync_global_devices(name)


def _check_can_listen(bind: str) -> None:
    """A one-line ValueError when no address of `bind` can be listened on here (not this host's,
    or the port taken): jaxlib's coordinator would end the process with a segfault instead."""
    host, port = split_host_port(bind, "distributed.bind_address")
    reasons = []
    try:
        found = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except OSError as e:
        found, reasons = [], [e.strerror or type(e).__name__]
    for family, kind, proto, _, where in found:
        try:
            with socket.socket(family, kind, proto) as probe:
                probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                probe.bind(where)
                return
        except OSError as e:
            reasons.append(e.strerror or type(e).__name__)
    raise ValueError(
        f"distributed.bind_address: process 0 cannot listen at {bind} "
        f"({'; '.join(dict.fromkeys(reasons))}); pass an address of this host that is free "
        f"as --distributed.bind-address (0.0.0.0:{port} for every interface)"
    )


def _wait_for_coordinator(address: str, timeout_s: int) -> None:
    """Returns once `host:port` accepts a TCP connection; ValueError after `timeout_s`."""
    host, port = split_host_port(address, "distributed.coordinator_address")
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with socket.create_connection((host, port), timeout=1.0):
                return
        except OSError as e:
            if time.monotonic() >= deadline:
                raise ValueError(
                    f"distributed.coordinator_address: nothing answered at {address} within "
                    f"distributed.timeout_s={timeout_s} s ({e.strerror or type(e).__name__}); "
                    f"is process 0 running there?"
                ) from None
            time.sleep(0.5)


def _int_or_env(value: int | None, variable: str) -> int | None:
    if value is not None:
        return value
    text = os.environ.get(variable)
    if text is None:
        return None
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{variable}: expected an integer, got {text!r}") from None
