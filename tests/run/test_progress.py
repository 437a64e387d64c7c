"""The progress display: compact counts, ETA from the per-seed rate, and its three modes."""

from __future__ import annotations

import math

from hrl4in_jax.run.progress import ProgressDisplay, eta, si, status_text


def test_compact_counts_and_eta():
    assert [si(x) for x in (950, 12_345, 4_560_000)] == ["950", "12.3k", "4.56M"]
    assert eta(1000, 10.0) == "0:01:40" and eta(10, 0.0) == "?"


def test_status_line_shows_steps_rate_return_success_and_eta():
    text = status_text(1_000_000, 2_000_000, 50_000.0, 9.5, 0.875, 1234, "0:00:20")
    assert text == (
        "1M/2M steps · 50k steps/s · return 9.5 · success 0.88 (1.23k episodes) · ETA 0:00:20"
    )
    assert "return - · success - · ETA" in status_text(0, 1, 1.0, math.nan, math.nan, 0, "?")


def test_lines_mode_prints_one_line_per_update_and_off_prints_nothing(capsys):
    with ProgressDisplay("lines", 4000, 0, num_seeds=2) as display:
        display.update(2000, 200.0, 1.0, 0.5, 8)  # 100 steps/s per seed: 20 s left
    assert capsys.readouterr().out.strip().endswith("ETA 0:00:20")
    with ProgressDisplay("off", 4000, 0, num_seeds=1) as display:
        display.update(2000, 200.0, 1.0, 0.5, 8)
    assert capsys.readouterr().out == ""
