"""A short learning check on the door env: each preset trains for a wall-clock budget, then
its per-chunk training metrics are printed as JSON lines.

What to look for is a first stage rising (`env/grasped`, the share of env steps spent grasping
the handle; `env/reward_progress`; `env/door_open`), not success at this budget. Each preset
runs as `python -m hrl4in_jax.train PRESET` in a child process that gets SIGTERM after
`--seconds` (it saves its last finished chunk and exits); its run folder stays in `--runs`.

    python benchmarks/door_learning_check.py --seconds 200 --runs /tmp/door_check
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax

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
    "env_steps_per_s",
)


def train_for(preset: str, seconds: float, run_dir: Path, extra: list[str]) -> dict:
    """Trains `preset` for `seconds` of wall-clock (compile included); returns how it ended."""
    args = [sys.executable, "-m", "hrl4in_jax.train", preset, "--run-dir", str(run_dir)]
    args += ["--progress", "lines", "--no-log-tensorboard", *extra]
    t0 = time.perf_counter()
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = process.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGTERM)
        out, _ = process.communicate()
    return {"returncode": process.returncode, "wall_s": round(time.perf_counter() - t0, 1),
            "tail": out[-600:]}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", nargs="+", default=["door-ppo", "door-hrl4in"])
    parser.add_argument("--seconds", type=float, default=200.0, help="per preset")
    parser.add_argument("--runs", default="door_check", help="folder for the run folders")
    parser.add_argument("extra", nargs="*", help="flags passed on to the trainer, after --")
    args = parser.parse_args()
    device = {"device": jax.devices()[0].device_kind, "jax_version": jax.__version__}
    for preset in args.presets:
        run_dir = Path(args.runs) / preset
        ended = train_for(preset, args.seconds, run_dir, args.extra)
        for record in read_records(run_dir / "metrics.jsonl"):
            line = {k: record[k] for k in FIELDS if k in record}
            print(json.dumps({"preset": preset, **line}), flush=True)
        print(json.dumps({"preset": preset, **device, **ended}), flush=True)


if __name__ == "__main__":
    main()
