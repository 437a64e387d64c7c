"""What a running job shows: a rich progress bar, one line per chunk, or nothing.

Steps count env steps per seed (the budget); steps/s counts all seeds together (the throughput),
averaged over this invocation's chunks without compilation, and sets the ETA.
"""

from __future__ import annotations

import datetime
import math

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn


def si(x: float) -> str:
    """Compact count: 950, 12.3k, 4.56M."""
    for div, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= div:
            return f"{x / div:.3g}{suffix}"
    return f"{x:.0f}"


def eta(remaining_steps: int, per_seed_steps_per_s: float) -> str:
    if not per_seed_steps_per_s > 0:
        return "?"
    return str(datetime.timedelta(seconds=round(remaining_steps / per_seed_steps_per_s)))


def status_text(
    env_steps: int,
    total: int,
    steps_per_s: float,
    ret: float,
    success: float,
    episodes: float,
    eta_text: str,
) -> str:
    """One status line; return and success are of the `episodes` that ended in the last chunk
    (all seeds), which the line names since a chunk can end few of them."""
    ret_text = "-" if math.isnan(ret) else f"{ret:.3g}"
    success_text = "-" if math.isnan(success) else f"{success:.2f} ({si(episodes)} episodes)"
    return (
        f"{si(env_steps)}/{si(total)} steps · {si(steps_per_s)} steps/s · "
        f"return {ret_text} · success {success_text} · ETA {eta_text}"
    )


class ProgressDisplay:
    """Context manager; `update` after each chunk with the per-seed env-step count."""

    def __init__(self, mode: str, total_env_steps: int, start_env_steps: int, num_seeds: int):
        self.mode = mode
        self.total = total_env_steps
        self.num_seeds = num_seeds
        self._console = Console()
        self._bar = None
        if mode == "bar":
            self._bar = Progress(
                BarColumn(), TextColumn("{task.description}"), console=self._console
            )
            self._task = self._bar.add_task("compiling ...", total=total_env_steps)
            self._bar.update(self._task, completed=start_env_steps)

    def __enter__(self) -> ProgressDisplay:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()

    def update(
        self, env_steps: int, steps_per_s: float, ret: float, success: float, episodes: float
    ) -> None:
        text = status_text(
            env_steps,
            self.total,
            steps_per_s,
            ret,
            success,
            episodes,
            eta(self.total - env_steps, steps_per_s / self.num_seeds),
        )
        if self._bar is not None:
            self._bar.update(self._task, completed=env_steps, description=text)
        elif self.mode == "lines":
            self._console.print(text, highlight=False, soft_wrap=True)
