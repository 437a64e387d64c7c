"""The background-job helper of the test suite (`tests/background.py`)."""

import subprocess
import sys
import threading
from pathlib import Path

import background
import pytest


@background.job
def echo(folder: Path) -> tuple[Path, subprocess.CompletedProcess]:
    return folder, background.run([sys.executable, "-c", "print('hi')"], 60)


@background.job
def failing(folder: Path) -> None:
    raise ValueError("from the job")


def test_a_job_gets_its_own_folder_and_its_child_output():
    folder, run = echo.result()
    assert folder.is_dir() and run.returncode == 0 and run.stdout == "hi\n"


def test_a_jobs_exception_reaches_the_test_that_reads_it():
    with pytest.raises(ValueError, match="from the job"):
        failing.result()


def test_jobs_are_found_by_the_names_a_test_uses():
    assert background.jobs_named_by(test_a_job_gets_its_own_folder_and_its_child_output) == [echo]
    assert background.jobs_named_by(test_a_child_over_its_time_limit_is_killed) == []


def test_a_child_over_its_time_limit_is_killed():
    child = background.spawn([sys.executable, "-c", "import time; time.sleep(60)"])
    with pytest.raises(subprocess.TimeoutExpired):
        background.finish(child, 0.5)
    assert child.returncode is not None


def test_a_job_the_lane_has_not_started_runs_in_the_thread_that_reads_it():
    started, gate, ran_in = threading.Event(), threading.Event(), {}

    def slow(folder):
        ran_in["slow"] = threading.current_thread()
        started.set()
        gate.wait(60)

    def quick(folder):
        ran_in["quick"] = threading.current_thread()
        return 7

    first, second = background.job(slow), background.job(quick)
    background.start([first, second])
    assert started.wait(60)  # the lane is inside `slow`
    assert second.result() == 7 and ran_in["quick"] is threading.current_thread()
    gate.set()
    first.result()
    assert ran_in["slow"] is not threading.current_thread()
