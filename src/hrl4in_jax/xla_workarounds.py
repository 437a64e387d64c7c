"""XLA flags that work around known runtime bugs, set before jax starts its backends.

jaxlib 0.10's CPU runtime can deadlock (every thread idle, the result never ready) when its
concurrency-optimised scheduler overlaps independent parts of one program that each use the
intra-op thread pool: HRL4IN's two levels updating side by side, vmapped over seeds, with GRU
≥ 64 on a 2-core machine (`tests/test_xla_workarounds.py`). Turning that scheduler off removes
it. The flag is set only for the jaxlib versions where we saw the bug and checked the flag
exists, since XLA aborts on flags it does not know; a user's own XLA_FLAGS setting wins.
"""

from __future__ import annotations

import importlib.metadata
import os

CPU_SCHEDULER_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler"
AFFECTED_JAXLIB = ("0.10.",)


def apply() -> None:
    """Appends the CPU scheduler flag to XLA_FLAGS for affected jaxlib versions."""
    flags = os.environ.get("XLA_FLAGS", "")
    if CPU_SCHEDULER_FLAG in flags:
        return
    try:
        version = importlib.metadata.version("jaxlib")
    except importlib.metadata.PackageNotFoundError:
        return
    if version.startswith(AFFECTED_JAXLIB):
        os.environ["XLA_FLAGS"] = f"{flags} {CPU_SCHEDULER_FLAG}=false".strip()
