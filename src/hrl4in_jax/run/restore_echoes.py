"""Keeps a failed checkpoint restore to the CLI's one-line error.

When one read of a damaged checkpoint fails, orbax closes its event loop with its other reads
still in flight. As they finish they report to that closed loop: `RuntimeError: Event loop is
closed` tracebacks and their collected coroutines through `sys.unraisablehook`, "... exception
was never retrieved" through the `asyncio` logger and a RuntimeWarning at exit — tens of lines
after the error, some printed while it is. The CLIs (and only they: these hooks are the
process's) drop exactly these reports; everything else passes on.
"""

from __future__ import annotations

import logging
import sys
import traceback
import warnings
from types import CoroutineType

READ_COROUTINE = "_read_array_index_and_device_put"  # orbax's read of one array


def drop_failed_restore_echoes() -> None:
    """Installs the filters; call once, at the start of a CLI process."""
    sys.unraisablehook = _dropping_echoes(sys.unraisablehook)
    logging.getLogger("asyncio").addFilter(_not_a_lost_read)
    warnings.filterwarnings(
        "ignore", f"coroutine '{READ_COROUTINE}' was never awaited", RuntimeWarning
    )


def _is_echo(unraisable) -> bool:
    """A read's result handed to the closed loop, or a read's coroutine collected unfinished."""
    target = unraisable.object
    if isinstance(target, CoroutineType):
        return target.__name__ == READ_COROUTINE
    value = unraisable.exc_value
    if not (isinstance(value, RuntimeError) and str(value) == "Event loop is closed"):
        return False
    return _passes_through(unraisable.exc_traceback, "call_soon_threadsafe")


def _dropping_echoes(hook):
    def unraisablehook(unraisable):
        if not _is_echo(unraisable):
            hook(unraisable)

    return unraisablehook


def _not_a_lost_read(record: logging.LogRecord) -> bool:
    """False for asyncio's "... exception was never retrieved" of an exception raised in a read."""
    lost = record.getMessage().split("\n", 1)[0].endswith("exception was never retrieved")
    error = record.exc_info[1] if record.exc_info else None
    return not (lost and error is not None and _passes_through(error.__traceback__, READ_COROUTINE))


def _passes_through(tb, function: str) -> bool:
    """Whether traceback `tb` has a frame of a function of that name."""
    return any(frame.name == function for frame in traceback.extract_tb(tb))
