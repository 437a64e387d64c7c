"""Ctrl-C or a scheduler's SIGTERM ends a run cleanly: after the current chunk, with a checkpoint.

The first SIGINT or SIGTERM only sets `requested`; the runner checks it between chunks. The
handlers are then put back, so a second signal acts as usual (KeyboardInterrupt, termination).
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopOnSignal:
    """Context manager; outside the main thread (where handlers can't be set) it does nothing."""

    def __init__(self):
        self.requested = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopOnSignal:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        self._restore()

    def _handle(self, signum, frame) -> None:
        self.requested = True
        self._restore()

    def _restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
