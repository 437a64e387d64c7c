"""A failed write of the run folder (a full disk, a quota, a folder turned read-only) as one line.

The runner stops at the first failed write of its log, events, checkpoints or summary and reports
`WriteError`'s line: what it was writing, why, the last committed checkpoint and what to do.
Everything committed stays (a checkpoint is renamed into place only once complete), so freeing
space and `--resume` continue the run exactly. orbax reports a failed save from its threads as
well, with a traceback per thread; `quiet_failed_saves` drops those reports (and only those)
while the runner's line says it once.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import re
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path

DISK_FULL = (errno.ENOSPC, errno.EDQUOT)
_OS_ERROR_CODE = re.compile(r"os_error_code='?(\d+)")
_STEP_FOLDER = re.compile(r"/(\d+)\.orbax-checkpoint-tmp")
_LOGGERS = ("absl", "asyncio")
_MARKERS = ("No space left on device", "Disk quota exceeded", "os_error_code=", "Failed writing")


class WriteError(Exception):
    """Writing `what` failed; `reason` is why, in words (the OS's where it said)."""

    def __init__(self, what: str, error: BaseException):
        self.what = what
        self.code = _error_code(error)
        self.reason = os.strerror(self.code) if self.code else _first_line(error)
        super().__init__(f"{self.reason} while writing {what}")

    @property
    def disk_full(self) -> bool:
        return self.code in DISK_FULL

    def message(self, last_checkpoint: int | None, run_dir: Path) -> str:
        """The one line: what failed, the last committed checkpoint, and how to go on."""
        fix = "free space" if self.disk_full else "fix that"
        kept = (
            f"the last checkpoint is update {last_checkpoint}"
            if last_checkpoint is not None
            else "no checkpoint was committed yet (a resume starts at update 0)"
        )
        reason = self.reason[0].lower() + self.reason[1:] if self.reason else "failed"
        return f"{reason} while writing {self.what}; {kept}; {fix} and --resume {run_dir}"


def checkpoint_what(error: BaseException, checkpoints: Path, pending: int | None) -> str:
    """What a failed save was writing: the step folder orbax names, else the pending save's."""
    step = next((m.group(1) for m in _STEP_FOLDER.finditer(_chain_text(error))), pending)
    return f"the checkpoint of update {step} ({checkpoints})" if step else str(checkpoints)


def is_write_failure(error: BaseException) -> bool:
    """An OSError in the chain, or an orbax/tensorstore error that says a write failed."""
    return _error_code(error) is not None or any(m in _chain_text(error) for m in _MARKERS)


@contextlib.contextmanager
def quiet_failed_saves() -> Iterator[None]:
    """Drops orbax's (absl's) and asyncio's reports of failed checkpoint writes while active."""
    added = [
        logger
        for logger in map(logging.getLogger, _LOGGERS)
        if _not_a_failed_write not in logger.filters
    ]
    for logger in added:
        logger.addFilter(_not_a_failed_write)
    try:
        yield
    finally:  # a CLI's process-wide filter (`drop_failed_save_echoes`) stays
        for logger in added:
            logger.removeFilter(_not_a_failed_write)


def drop_failed_save_echoes() -> None:
    """The same for the whole process: a CLI calls it once, for the reports that come when the
    failed writes' asyncio tasks are collected, after the run (at exit), and for the
    never-awaited coroutines of those writes that Python warns of at exit (the CLI runs none
    of its own)."""
    for name in _LOGGERS:
        logging.getLogger(name).addFilter(_not_a_failed_write)  # once: addFilter skips a repeat
    warnings.filterwarnings("ignore", r"coroutine '.*' was never awaited", RuntimeWarning)


def _not_a_failed_write(record: logging.LogRecord) -> bool:
    if record.levelno < logging.ERROR:
        return True
    error = record.exc_info[1] if record.exc_info else None
    text = record.getMessage() + ("" if error is None else _chain_text(error))
    from_orbax = "orbax" in record.pathname or "orbax" in text or _raised_in_orbax(error)
    return not (from_orbax and any(m in text for m in _MARKERS))


def _raised_in_orbax(error: BaseException | None) -> bool:
    """Whether a frame of the error's traceback (or its causes') is orbax's."""
    return error is not None and any(
        "orbax" in frame.filename
        for e in _chain(error)
        for frame in traceback.extract_tb(e.__traceback__)
    )


def _chain(error: BaseException) -> Iterator[BaseException]:
    seen = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        yield error
        error = error.__cause__ or error.__context__


def _chain_text(error: BaseException) -> str:
    return "\n".join(f"{type(e).__name__}: {e}" for e in _chain(error))


def _error_code(error: BaseException) -> int | None:
    """The errno of the first OSError in the chain, else the code orbax's message quotes."""
    for e in _chain(error):
        if isinstance(e, OSError) and e.errno:
            return e.errno
    found = _OS_ERROR_CODE.search(_chain_text(error))
    return int(found.group(1)) if found else None


def _first_line(error: BaseException) -> str:
    *_, last = _chain(error)
    return (str(last).strip().splitlines() or [type(last).__name__])[0][:200]
