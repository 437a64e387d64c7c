"""Fault injection: full disks, a read-only folder, torn and damaged logs, kill -9 inside
checkpoint writes, bad paths.

Every case asserts the CLI's one line and exit code, that nothing committed is lost, and that the
resume afterwards ends bit for bit where an uninterrupted run does. The CLI runs in-process with
the fake learner (`fake_learner.py`), so each case costs milliseconds of compile; the full-disk
and read-only cases mount a small tmpfs, which needs root (skipped otherwise). The kill -9 cases
run in child processes, a background job (`tests/background.py`).
"""

from __future__ import annotations

import errno
import functools
import gc
import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import background
import jax
import pytest
from fake_learner import make_fake_learner, tiny_config
from test_runner import QUIET, assert_trees_equal, latest_state, uninterrupted

from hrl4in_jax import train
from hrl4in_jax.learners.api import Learner
from hrl4in_jax.run import runner
from hrl4in_jax.run.run_folder import RunFolder

# orbax's async readers and writers of a failed save are collected later, with an ignored error
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")

UPDATES = 9
CONFIG = tiny_config(UPDATES, num_seeds=2)  # what TINY gives the fake learner
TINY = ["toy-ppo", "--num-envs", "2", "--num-steps", "4", "--ppo.num-minibatches", "1",
        "--total-env-steps", str(8 * UPDATES), "--chunk-updates", "3", "--num-seeds", "2",
        "--checkpoint-every", "1", "--progress", "off"]  # fmt: skip
TO_THE_END = ["--stop-after-updates", "100"]  # a resume keeps the run options it was given
LEARNER = make_fake_learner()


def use(monkeypatch, learner: Learner) -> None:
    """The CLI trains `learner` (its params: the `params` leaf) whatever the preset says, with
    its chunks compiled once for the module."""
    monkeypatch.setattr(train, "make_learner", lambda config: learner)
    params = SimpleNamespace(policy_params=lambda state: state["params"])
    monkeypatch.setattr(train, "entry", lambda algo: params)
    monkeypatch.setattr(train.runner, "SeedChunks", compiled_once)


_COMPILED: dict[int, runner.SeedChunks] = {}
_SEED_CHUNKS = runner.SeedChunks


def compiled_once(
    learner: Learner, placement=None, params_of=None, compiler_options=None
) -> runner.SeedChunks:
    if id(learner) not in _COMPILED:
        _COMPILED[id(learner)] = _SEED_CHUNKS(learner, placement, params_of, compiler_options)
    return _COMPILED[id(learner)]


@functools.cache
def uninterrupted_state():
    return uninterrupted(LEARNER, CONFIG, UPDATES)[0]


def error_line(capfd) -> str:
    """The CLI's stderr, which must be exactly one line."""
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def assert_exact(run_dir: Path) -> None:
    """The run's final checkpoint equals the train state of an uninterrupted run."""
    step, state = latest_state(RunFolder(run_dir), LEARNER, CONFIG)
    assert step == UPDATES
    assert_trees_equal(state, uninterrupted_state())


def stopped_run(monkeypatch, capfd, run_dir: Path, after: int) -> Path:
    """A run of the fake learner stopped after `after` updates (its checkpoint saved)."""
    use(monkeypatch, LEARNER)
    assert train.main([*TINY, "--run-dir", str(run_dir), "--stop-after-updates", str(after)]) == 0
    capfd.readouterr()
    return run_dir


def logged_updates(run_dir: Path) -> list[int]:
    return [json.loads(x)["update"] for x in (run_dir / "metrics.jsonl").read_text().splitlines()]


# ---- full disk and read-only folder (a small tmpfs) ----


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs, unmounted afterwards; skipped without root or where mount is refused."""
    if os.geteuid() != 0:
        pytest.skip("a full disk needs a small tmpfs, and only root can mount one")
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)], capture_output=True
    )
    if mounted.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({mounted.stderr.decode().strip()})")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=True)


def fill(disk: Path, leave_bytes: int = 0) -> Path:
    """Fills `disk` up but for about `leave_bytes`; removing the returned file frees it."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        while True:
            os.write(fd, b"\0" * 65536)
    except OSError as e:
        assert e.errno == errno.ENOSPC
    try:
        while True:
            os.write(fd, b"\0" * 512)
    except OSError:
        pass
    finally:
        os.close(fd)
    os.truncate(filler, max(filler.stat().st_size - leave_bytes, 0))
    return filler


def filling_learner(disk: Path, at_update: int, leave_bytes: int) -> Learner:
    """The fake learner, filling `disk` from inside update `at_update` (once)."""
    filled = []

    def fill_once(step):
        if int(step) == at_update and not filled:
            filled.append(fill(disk, leave_bytes))

    def update(state):
        new, metrics = LEARNER.update(state)
        jax.debug.callback(fill_once, new["update"])
        return new, metrics

    return Learner(init=LEARNER.init, update=update)


@pytest.mark.parametrize(
    ("at_update", "leave_bytes"),
    [(2, 0), (5, 0), (5, 64 << 10)],
    ids=["before-the-first-checkpoint", "mid-run", "mid-run-room-for-the-log"],
)
def test_a_disk_that_fills_is_one_line_and_free_space_then_resume_is_exact(
    small_disk, monkeypatch, capfd, at_update, leave_bytes
):
    """Regression: 3–9 orbax and Python tracebacks and no summary.json."""
    run_dir = small_disk / "run"
    use(monkeypatch, filling_learner(small_disk, at_update, leave_bytes))
    assert train.main([*TINY, "--run-dir", str(run_dir)]) == 74
    # orbax's failed writes leave asyncio futures whose exceptions nobody reads; finalised by a
    # later garbage collection inside Python 3.11's `ast.parse` (tyro's), their logged traceback
    # parses again and the outer parse raises SystemError; collect them here
    gc.collect()
    line = error_line(capfd)
    committed = RunFolder(run_dir).checkpoint_steps()
    kept = f"the last checkpoint is update {committed[-1]}" if committed else "no checkpoint was"
    assert line.startswith("error: no space left on device while writing "), line
    assert f"; {kept}" in line and line.endswith(f"; free space and --resume {run_dir}")
    assert all(step < at_update for step in committed)
    (small_disk / "filler").unlink()
    use(monkeypatch, LEARNER)
    assert train.main(["--resume", str(run_dir)]) == 0
    assert_exact(run_dir)
    assert logged_updates(run_dir) == [3, 6, 9]
    assert json.loads((run_dir / "summary.json").read_text())["status"] == "complete"


def test_a_full_disk_at_resume_is_one_line_and_leaves_no_half_written_file(
    small_disk, monkeypatch, capfd
):
    run_dir = stopped_run(monkeypatch, capfd, small_disk / "run", after=3)
    before = sorted(p.name for p in run_dir.iterdir())
    filler = fill(small_disk)
    assert train.main(["--resume", str(run_dir)]) == 2
    assert error_line(capfd) == (
        f"error: resume: cannot write {run_dir / 'config.yaml'} (No space left on device)"
    )
    assert sorted(p.name for p in run_dir.iterdir()) == before
    filler.unlink()
    assert train.main(["--resume", str(run_dir), *TO_THE_END]) == 0
    assert_exact(run_dir)


def test_a_read_only_folder_is_one_line_and_resumes_once_writable(small_disk, monkeypatch, capfd):
    run_dir = stopped_run(monkeypatch, capfd, small_disk / "run", after=3)
    RunFolder(run_dir).unlock()  # its lock file open for writing would keep the mount writable
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    try:
        assert train.main(["--resume", str(run_dir)]) == 2
        assert error_line(capfd) == (
            f"error: resume: cannot write in {run_dir} (Read-only file system)"
        )
        assert train.main([*TINY, "--run-dir", str(small_disk / "new")]) == 2
        assert error_line(capfd) == (
            f"error: run_dir: cannot create {small_disk / 'new'} (Read-only file system)"
        )
    finally:
        subprocess.run(["mount", "-o", "remount,rw", str(small_disk)], check=True)
    assert train.main(["--resume", str(run_dir), *TO_THE_END]) == 0
    assert_exact(run_dir)


REAL = ["toy-ppo", "--num-envs", "4", "--num-steps", "8", "--network.hidden-size", "8",
        "--network.gru-size", "8", "--ppo.num-minibatches", "2", "--ppo.update-epochs", "1",
        "--total-env-steps", "128", "--chunk-updates", "2", "--progress", "off"]  # fmt: skip


@background.job
def full_disk_cli(folder: Path) -> dict | str:
    """The real CLI and learner in their own processes (orbax's reports at exit included): 2
    updates, a resume on a disk with room for the log but not a checkpoint, one after freeing."""
    if os.geteuid() != 0:
        return "a full disk needs a small tmpfs, and only root can mount one"
    disk = folder / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(disk)])
    if mounted.returncode:
        return "cannot mount a tmpfs here"
    env = dict(
        background.package_flags_env(),
        JAX_COMPILATION_CACHE_DIR=str(folder / "xla"),
        JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
    )
    cli = [sys.executable, "-m", "hrl4in_jax.train"]
    run_dir, more = disk / "run", ["--stop-after-updates", "100"]
    try:
        runs = {"first": background.run([*cli, *REAL, "--run-dir", str(run_dir),
                                         "--stop-after-updates", "2"], 300, env=env)}  # fmt: skip
        filler = fill(disk, 40 << 10)
        runs["full"] = background.run([*cli, "--resume", str(run_dir), *more], 300, env=env)
        runs["committed"] = RunFolder(run_dir).checkpoint_steps()
        filler.unlink()
        runs["freed"] = background.run([*cli, "--resume", str(run_dir), *more], 300, env=env)
        runs["summary"] = json.loads((run_dir / "summary.json").read_text())
        return runs
    finally:
        subprocess.run(["umount", "-l", str(disk)])


def test_the_cli_on_a_full_disk_says_one_line_and_resumes_once_freed():
    runs = full_disk_cli.result()
    if isinstance(runs, str):
        pytest.skip(runs)
    assert runs["first"].returncode == 0, runs["first"].stderr[-2000:]
    full = runs["full"]
    assert full.returncode == 74, full.stderr[-3000:]
    lines = full.stderr.strip().splitlines()
    assert len(lines) == 1, full.stderr[-3000:]
    line = lines[0]
    assert line.startswith("error: no space left on device while writing "), line
    assert line.endswith("; the last checkpoint is update 2; free space and --resume " + str(
        Path(runs["summary"]["run_dir"])))  # fmt: skip
    assert runs["committed"] == [2]
    assert runs["freed"].returncode == 0, runs["freed"].stderr[-2000:]
    assert runs["summary"]["status"] == "complete" and runs["summary"]["latest_checkpoint"] == 4


# ---- torn and damaged log lines ----


def test_a_torn_last_log_line_does_not_block_the_resume(tmp_path, monkeypatch, capfd):
    """Regression: a bare JSON parser message naming no file."""
    run_dir = stopped_run(monkeypatch, capfd, tmp_path / "run", after=6)
    with (run_dir / "metrics.jsonl").open("a") as log:
        log.write('{"update": 9, "env_steps": 72, "wall_s": 0.4')  # a crash mid-write
    assert train.main(["--resume", str(run_dir), *TO_THE_END]) == 0
    assert_exact(run_dir)
    assert logged_updates(run_dir) == [3, 6, 9]


def test_a_damaged_log_line_before_the_checkpoint_is_one_line_naming_it(
    tmp_path, monkeypatch, capfd
):
    run_dir = stopped_run(monkeypatch, capfd, tmp_path / "run", after=6)
    log = run_dir / "metrics.jsonl"
    good = log.read_text().splitlines()
    log.write_text("\n".join([good[0], '{"update": 4, "los', good[1]]) + "\n")
    assert train.main(["--resume", str(run_dir)]) == 2
    assert error_line(capfd).startswith(
        f"error: metrics_log: line 2 of {log} is damaged before the record of update 6 ("
    )
    log.write_text("\n".join(good) + "\n")  # the line deleted
    assert train.main(["--resume", str(run_dir), *TO_THE_END]) == 0
    assert_exact(run_dir)


# ---- bad paths ----


@pytest.mark.parametrize("case", ["file", "under-a-file", "resume-a-file", "resume-nothing"])
def test_bad_run_paths_are_one_line_and_create_nothing(tmp_path, monkeypatch, capfd, case):
    use(monkeypatch, LEARNER)
    (tmp_path / "file").write_text("")
    args, expected = {
        "file": (["--run-dir", "file"], "error: run_dir: {t}/file is a file; expected a folder"),
        "under-a-file": (
            ["--run-dir", "file/run"],
            "error: run_dir: cannot create {t}/file/run (Not a directory)",
        ),
        "resume-a-file": (
            ["--resume", "file"],
            "error: resume: {t}/file/config.yaml not found; is {t}/file a run folder?",
        ),
        "resume-nothing": (
            ["--resume", "none"],
            "error: resume: {t}/none/config.yaml not found; is {t}/none a run folder?",
        ),
    }[case]
    args = [a if a.startswith("--") else str(tmp_path / a) for a in args]
    before = sorted(tmp_path.rglob("*"))
    assert train.main([*TINY, *args] if args[0] == "--run-dir" else args) == 2
    assert error_line(capfd) == expected.format(t=tmp_path)
    assert sorted(tmp_path.rglob("*")) == before


def test_a_budget_too_large_for_int32_then_the_same_folder_trains(tmp_path, monkeypatch, capfd):
    """Regression: the OverflowError came after the folder existed, which then refused it."""
    run_dir = tmp_path / "run"
    use(monkeypatch, LEARNER)
    huge = [a if a != str(8 * UPDATES) else str(10**14) for a in TINY]
    assert train.main([*huge, "--run-dir", str(run_dir)]) == 2
    assert error_line(capfd).startswith("error: total_env_steps: expected at most ")
    assert not run_dir.exists()
    assert train.main([*TINY, "--run-dir", str(run_dir)]) == 0
    assert_exact(run_dir)


# ---- kill -9 inside checkpoint writes (child processes) ----

CHILD = Path(__file__).with_name("kill_during_save.py")


def killed_runs(folder: Path) -> dict:
    """Counts orbax's calls from the 2nd save on, then kills runs at random points of them (and
    one inside the first save, before any checkpoint is committed)."""
    env = dict(background.package_flags_env(), PYTHONPATH=str(CHILD.parent))
    child = [sys.executable, str(CHILD)]
    calibration = background.run([*child, str(folder / "count"), "2", "0"], 300, env=env)
    assert calibration.returncode == 0, calibration.stderr[-2000:]
    total = int(calibration.stdout.split()[-1])
    draw = random.Random(34)
    points = [(2, int(total * draw.uniform(0.02, 0.8))) for _ in range(4)] + [(1, 300)]
    runs = {}
    for save, kill_at in points:
        run_dir = folder / f"save{save}-call{kill_at}"
        done = background.run([*child, str(run_dir), str(save), str(kill_at)], 300, env=env)
        runs[run_dir] = (done.returncode, done.stderr[-2000:])
    return runs


kills = background.job(killed_runs)


def test_kill_9_at_random_points_of_checkpoint_writes_then_resume_is_exact():
    for run_dir, (code, err) in kills.result().items():
        assert code == -signal.SIGKILL, (run_dir.name, err)
        folder = RunFolder(run_dir)
        chunks = compiled_once(LEARNER)
        summary = runner.run_chunked(chunks, CONFIG, QUIET, folder, "t", resume=True)
        assert summary["status"] == "complete", (run_dir.name, summary)
        assert_exact(run_dir)
        assert logged_updates(run_dir) == [3, 6, 9], run_dir.name
