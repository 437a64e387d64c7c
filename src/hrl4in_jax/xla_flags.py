"""XLA flags the package's entry points (the CLIs, benchmarks, experiments, the notebook) set
before jax starts its backends; importing the package sets none. A user's own XLA_FLAGS setting
of any of them wins; a program of one's own that wants them calls `apply()` before any jax work.

- `--xla_gpu_deterministic_ops=true`: the same config and seed give the same numbers in every
  process on the same GPU, so a run resumed from a checkpoint continues the identical trajectory.
  Without it XLA's GPU compiler picks its kernels by timing them, and two processes compiling
  the same program trained to different numbers (`benchmarks/determinism.py`); no effect on CPU.
- `--xla_cpu_enable_concurrency_optimized_scheduler=false`, for jaxlib 0.10 only: its CPU runtime
  can deadlock (every thread idle, the result never ready) when that scheduler overlaps
  independent parts of one program that each use the intra-op thread pool: HRL4IN's two levels
  updating side by side, vmapped over seeds, on a 2-core machine (the regression: the HRL4IN
  learning check in `tests/learners/test_hrl4in.py`, run in a fresh process). Set only for the
  jaxlib versions where we saw the bug and checked the flag exists, since XLA aborts on flags it
  does not know.

Per program, `cpu_program_options` gives the XLA options a program compiles with on the CPU
(`jax.jit(..., compiler_options=...)`): an env's registry entry names those that suit programs
stepping it, e.g. the door env's MJX physics, and they apply only to jaxlib versions where we
measured them, so the toy's programs and other versions keep XLA's defaults.
"""

from __future__ import annotations

import importlib.metadata
import os
from collections.abc import Iterable
from typing import Any

GPU_DETERMINISM_FLAG = "--xla_gpu_deterministic_ops"
CPU_SCHEDULER_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler"
AFFECTED_JAXLIB = ("0.10.",)


MEASURED_CPU_OPTIONS_JAXLIB = ("0.10.",)


def _jaxlib_version() -> str:
    try:
        return importlib.metadata.version("jaxlib")
    except importlib.metadata.PackageNotFoundError:
        return ""


def cpu_program_options(options: Iterable[tuple[str, Any]]) -> dict[str, Any] | None:
    """`options` as `jax.jit`'s `compiler_options` when this process compiles for the CPU with a
    jaxlib where they were measured; None (XLA's defaults) otherwise or when there are none."""
    import jax  # here, so that importing this module starts no backend

    options = dict(options)
    measured = _jaxlib_version().startswith(MEASURED_CPU_OPTIONS_JAXLIB)
    return options if options and measured and jax.default_backend() == "cpu" else None


def apply() -> None:
    """Adds the flags above to this process's XLA_FLAGS (`with_package_flags`)."""
    flags = with_package_flags(os.environ.get("XLA_FLAGS", ""))
    if flags:
        os.environ["XLA_FLAGS"] = flags


def with_package_flags(flags: str) -> str:
    """`flags` with the flags above appended, each unless `flags` already names it."""
    wanted = [(GPU_DETERMINISM_FLAG, "true")]
    if _jaxlib_version().startswith(AFFECTED_JAXLIB):
        wanted.append((CPU_SCHEDULER_FLAG, "false"))
    for flag, value in wanted:
        if flag not in flags:
            flags = f"{flags} {flag}={value}".strip()
    return flags
