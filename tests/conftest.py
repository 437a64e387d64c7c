"""Shared test hooks: the package's XLA flags for in-process tests, and the background jobs
some tests read."""

import background
import pytest

from hrl4in_jax import xla_flags

xla_flags.apply()  # as the CLIs do: in-process tests run under the flags training runs get


@pytest.hookimpl(trylast=True)  # after -k and -m have deselected
def pytest_collection_modifyitems(session, config, items):
    """The tests that read a background job go last, so the others run beside the jobs, and
    their modules in reverse order: the lane starts the jobs from the first, the session's
    thread (once the other tests are done) from the last."""
    jobs = {id(item): background.jobs_named_by(getattr(item, "function", None)) for item in items}
    reading = [item for item in items if jobs[id(item)]]
    modules = list(dict.fromkeys(item.module for item in reading))
    last = sorted(reading, key=lambda item: -modules.index(item.module))  # stable within one
    items[:] = [item for item in items if not jobs[id(item)]] + last
    if not config.option.collectonly and not hasattr(config, "workerinput"):  # xdist: on read
        background.start(j for item in reading for j in jobs[id(item)])


def pytest_sessionfinish(session, exitstatus):
    background.stop()


def pytest_terminal_summary(terminalreporter):
    """How long each background job took (they run beside the tests, one at a time)."""
    if background.durations:
        terminalreporter.section("background jobs")
        for name, seconds in sorted(background.durations.items(), key=lambda kv: -kv[1]):
            terminalreporter.write_line(f"{seconds:7.1f} s  {name}")
