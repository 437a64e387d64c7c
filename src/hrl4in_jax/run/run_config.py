"""How a run is driven and recorded: its folder, checkpoint cadence, logs, display and devices.

These fields never change what is learned (the device layout only changes the order of float
reductions), so a resumed run may change any of them.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

PROGRESS_MODES = ("bar", "lines", "off")
MESH_LAYOUTS = ("envs", "seeds")


def split_host_port(address: str, field: str) -> tuple[str, int]:
    """`(host, port)` of `host:port` (`[v6]:port` too); a one-line ValueError naming `field`."""
    host, sep, port = str(address).rpartition(":")
    if not sep or not host.strip("[]") or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{field}: expected host:port, got {address!r}")
    return host.strip("[]"), int(port)


@dataclasses.dataclass(frozen=True)
class DistributedConfig:
    """One process of a multi-process run (`jax.distributed`); all unset: a single process.

    Unset fields fall back to the environment: JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES,
    JAX_PROCESS_ID.
    """

    coordinator_address: str | None = None
    """host:port where process 0 serves the coordinator; the same on every process."""
    bind_address: str | None = None
    """host:port where process 0's coordinator listens (JAX_COORDINATOR_BIND_ADDRESS); default:
    coordinator_address, so a loopback address stays on loopback. 0.0.0.0:PORT or [::]:PORT
    listens on every interface."""
    num_processes: int | None = None
    process_id: int | None = None
    """0 … num_processes − 1; process 0 writes the logs and the run folder's files."""
    auto: bool = False
    """Let JAX detect the cluster (SLURM, Open MPI, Kubernetes, ...) instead of the fields."""
    timeout_s: int = 60
    """Give up with an error when the processes have not all met within this many seconds."""

    def validate(self) -> DistributedConfig:
        for name in ("coordinator_address", "bind_address"):
            value = getattr(self, name)
            if value is not None:
                split_host_port(value, f"distributed.{name}")
        if (
            not isinstance(self.timeout_s, int)
            or isinstance(self.timeout_s, bool)
            or (self.timeout_s < 1)
        ):
            raise ValueError(
                f"distributed.timeout_s: expected a positive integer, got {self.timeout_s!r}"
            )
        if self.num_processes is not None and self.num_processes < 1:
            raise ValueError(
                f"distributed.num_processes: expected a positive integer, "
                f"got {self.num_processes!r}"
            )
        if self.process_id is not None and (
            self.process_id < 0
            or (self.num_processes is not None and self.process_id >= self.num_processes)
        ):
            limit = "num_processes − 1" if self.num_processes is None else self.num_processes - 1
            raise ValueError(
                f"distributed.process_id: expected an integer in 0 … {limit}, "
                f"got {self.process_id!r}"
            )
        return self


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """The run folder and what is written there between chunks."""

    run_dir: str | None = None
    """Run folder; default runs/<preset>-<timestamp>."""
    resume: str | None = None
    """Continue the run in this folder from its latest checkpoint (same trajectory)."""
    checkpoint_every: int = 10
    """Save a checkpoint every this many chunks (and always at the end)."""
    keep_checkpoints: int = 3
    """Keep the last this many checkpoints, plus the best (its chunk's success as a Wilson lower
    bound over the chunk's episodes, then return)."""
    stop_after_updates: int | None = None
    """End this invocation after this many more updates, with a checkpoint (for time-boxed jobs)."""
    log_tensorboard: bool = True
    """Write TensorBoard events beside metrics.jsonl."""
    progress: Literal["bar", "lines", "off"] = "bar"
    """Live progress bar, one printed line per chunk, or nothing until the summary."""
    devices: int = 0
    """Devices to train on, over all processes (0: every visible device)."""
    mesh_layout: Literal["envs", "seeds"] = "envs"
    """Split each seed's env batch over the devices ('envs'), or whole seeds ('seeds')."""
    distributed: DistributedConfig = DistributedConfig()

    def validate(self) -> RunConfig:
        """Raises ValueError naming the first invalid field; returns self when all is well."""
        for name in ("checkpoint_every", "keep_checkpoints"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if self.stop_after_updates is not None and self.stop_after_updates < 1:
            raise ValueError(
                f"stop_after_updates: expected a positive integer or None, "
                f"got {self.stop_after_updates!r}"
            )
        if self.progress not in PROGRESS_MODES:
            raise ValueError(
                f"progress: expected one of {', '.join(PROGRESS_MODES)}, got {self.progress!r}"
            )
        if not isinstance(self.devices, int) or isinstance(self.devices, bool) or self.devices < 0:
            raise ValueError(
                f"devices: expected 0 (every device) or a positive integer, got {self.devices!r}"
            )
        if self.mesh_layout not in MESH_LAYOUTS:
            raise ValueError(
                f"mesh_layout: expected one of {', '.join(MESH_LAYOUTS)}, got {self.mesh_layout!r}"
            )
        self.distributed.validate()
        return self
