"""TensorBoard scalars written in the caller's thread, so that a failed write raises there.

tensorboardX's `SummaryWriter` writes from a thread of its own: when a write fails (a full disk)
that thread dies with a traceback, and the next `add_scalar` or `flush` waits on its queue for
ever. These events are the same (`events.out.tfevents.*`, one scalar summary per event, and the
purge marker a resumed run writes so that TensorBoard hides the events past its checkpoint).
"""

from __future__ import annotations

import time
from pathlib import Path

from tensorboardX.event_file_writer import EventsWriter
from tensorboardX.proto.event_pb2 import Event, SessionLog
from tensorboardX.summary import scalar


class ScalarEvents:
    """One event file in `logdir`; `purge_step`: hide the events at or past that step."""

    def __init__(self, logdir: Path, purge_step: int | None = None):
        Path(logdir).mkdir(parents=True, exist_ok=True)
        self._events = EventsWriter(str(Path(logdir) / "events"))
        if purge_step is not None:
            self._events.write_event(Event(step=purge_step, file_version="brain.Event:2"))
            start = SessionLog(status=SessionLog.START)
            self._events.write_event(Event(step=purge_step, session_log=start))

    def add_scalar(self, tag: str, value: float, step: int) -> None:
        event = Event(wall_time=time.time(), step=int(step), summary=scalar(tag, value))
        self._events.write_event(event)

    def flush(self) -> None:
        self._events.flush()

    def close(self) -> None:
        self._events.close()
