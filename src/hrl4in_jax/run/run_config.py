"""How a run is driven and recorded: its folder, checkpoint cadence, logs and display.

These fields never change what is learned, so a resumed run may change any of them.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

PROGRESS_MODES = ("bar", "lines", "off")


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
    """Keep the last this many checkpoints, plus the best (mean success, then return)."""
    stop_after_updates: int | None = None
    """End this invocation after this many more updates, with a checkpoint (for time-boxed jobs)."""
    log_tensorboard: bool = True
    """Write TensorBoard events beside metrics.jsonl."""
    progress: Literal["bar", "lines", "off"] = "bar"
    """Live progress bar, one printed line per chunk, or nothing until the summary."""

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
        return self
