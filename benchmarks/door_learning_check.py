"""A short learning check on the door env: one or more runs train for one wall-clock budget,
then their per-chunk training metrics are printed as JSON lines.

What to look for is a first stage rising (`env/grasped`, the share of env steps spent grasping
the handle; `env/reward_progress`; `env/door_open`), not success at this budget. Each run is
`python -m hrl4in_jax.train PRESET [FLAGS]` in a child process; all start together and get
SIGTERM after `--seconds` (each saves its last finished chunk and exits); run folders stay in
`--runs`, and a run whose folder holds a run already continues it (`--resume`, its saved
config), so the same command again continues every run. Processes on one GPU take turns, so n
runs each get about 1/n of it: give one run the budget, or several only to compare them at
equal wall-clock (benchmarks/RESULTS.md). A run is a preset name, or `LABEL=PRESET FLAGS...`
for a variant:

    python benchmarks/door_learning_check.py --seconds 200 --runs /tmp/door_check \
        door-ppo door-hrl4in "freeze300=door-hrl4in --hrl.hl-freeze-updates 300"
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax

from hrl4in_jax import xla_flags
from hrl4in_jax.run.metrics_log import read_records

FIELDS = (
    "update",
    "env_steps",
    "episodes",
    "success",
    "episode_return",
    "env/grasped",
    "env/door_open",
    "env/reward_progress",
    "env/collision",
    "energy_saving",
    "subgoal_success",
    "selector/base-only",
    "intrinsic_return",
    "steps_per_s",
)
STOP_GRACE_S = 120.0  # after SIGTERM: the chunk in flight finishes and is saved


def parse_run(spec: str) -> tuple[str, list[str]]:
    """`PRESET` or `LABEL=PRESET FLAGS...` -> (label, trainer arguments)."""
    label, _, rest = spec.partition("=") if "=" in spec.split(" ")[0] else ("", "", spec)
    words = shlex.split(rest)
    if not words:
        raise SystemExit(f"door_learning_check: run {spec!r}: expected PRESET [FLAGS...]")
    return label or words[0], words


def start(words: list[str], run_dir: Path, extra: list[str]) -> subprocess.Popen:
    """Starts one trainer child (a resume where `run_dir` holds a run), its output appended to
    `<run_dir>.log` (no pipe to fill)."""
    args = [sys.executable, "-m", "hrl4in_jax.train"]
    if (run_dir / "config.yaml").exists():
        args += ["--resume", str(run_dir), "--progress", "lines", "--no-log-tensorboard"]
    else:
        args += [*words[:1], "--run-dir", str(run_dir), "--progress", "lines"]
        args += ["--no-log-tensorboard", *words[1:], *extra]
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{run_dir}.log", "a") as log:
        return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)


def stop_all(children: dict[str, subprocess.Popen], deadline: float) -> None:
    """Waits until every child ends or `deadline` passes; then one SIGTERM each, and a kill
    for any child still running `STOP_GRACE_S` later."""
    while time.perf_counter() < deadline and any(c.poll() is None for c in children.values()):
        time.sleep(1.0)
    for child in children.values():
        if child.poll() is None:
            child.send_signal(signal.SIGTERM)
    for child in children.values():
        try:
            child.wait(timeout=max(1.0, deadline + STOP_GRACE_S - time.perf_counter()))
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs_", nargs="*", metavar="RUN", default=["door-ppo", "door-hrl4in"])
    parser.add_argument("--seconds", type=float, default=200.0, help="wall-clock, compile included")
    parser.add_argument("--runs", default="door_check", help="folder for the run folders")
    parser.add_argument("--extra", default="", help="flags passed on to every trainer")
    args = parser.parse_args()
    runs = [parse_run(spec) for spec in args.runs_]
    device = {"device": jax.devices()[0].device_kind, "jax_version": jax.__version__}
    t0 = time.perf_counter()
    children = {
        label: start(words, Path(args.runs) / label, shlex.split(args.extra))
        for label, words in runs
    }
    stop_all(children, t0 + args.seconds)
    for label, words in runs:
        run_dir = Path(args.runs) / label
        records = (
            read_records(run_dir / "metrics.jsonl") if (run_dir / "metrics.jsonl").exists() else []
        )
        for record in records:
            line = {k: record[k] for k in FIELDS if k in record}
            print(json.dumps({"run": label, **line}), flush=True)
        tail = Path(f"{run_dir}.log").read_text()[-600:]
        ended = {"returncode": children[label].returncode, "tail": tail}
        print(json.dumps({"run": label, "argv": words, "concurrent": len(runs), **device, **ended}))
    print(json.dumps({"wall_s": round(time.perf_counter() - t0, 1), **device}), flush=True)


if __name__ == "__main__":
    main()
