"""`python -m hrl4in_jax.train door-hac` end to end on a tiny budget, then the evaluator on its
run folder (in child processes, a background job: the door's MJX compile is slow on CPU)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import background

from hrl4in_jax.run.metrics_log import read_records


@background.job
def door_hac_run(folder: Path) -> dict:
    run_dir = folder / "run"
    train = [sys.executable, "-m", "hrl4in_jax.train", "door-hac", "--num-envs", "2"]
    train += ["--num-steps", "12", "--total-env-steps", "48", "--env.door.max-steps", "10"]
    train += ["--hac.horizon", "4", "--hac.batch-size", "8", "--hac.buffer-episodes", "4"]
    train += ["--hac.learning-starts", "0", "--hac.hidden", "8", "--ppo.num-minibatches", "1"]
    train += ["--chunk-updates", "2", "--run-dir", str(run_dir), "--progress", "off"]
    env = background.package_flags_env()
    trained = background.run(train, 900, env=env)
    out = folder / "eval.json"
    evaluate = [sys.executable, "-m", "hrl4in_jax.evaluate", str(run_dir), "--episodes", "2"]
    evaluated = background.run(evaluate + ["--greedy", "--out", str(out)], 900, env=env)
    return {
        "train": trained,
        "evaluate": evaluated,
        "eval": json.loads(out.read_text()) if out.exists() else None,
        "log": read_records(run_dir / "metrics.jsonl") if trained.returncode == 0 else [],
    }


def test_door_hac_trains_from_the_cli_and_evaluates():
    outcome = door_hac_run.result()
    train, evaluate = outcome["train"], outcome["evaluate"]
    assert train.returncode == 0, train.stderr[-2000:]
    assert "complete: 48 env steps per seed" in train.stdout
    last = outcome["log"][-1]
    assert last["update"] == 2 and last["learning"] == [1.0]
    for key in ("low/subgoal_hit_rate", "high/penalty_rate", "high/q_min", "env/door_angle"):
        assert key in last
    assert last["low/buffer_rows"][0] > 0 and last["high/buffer_rows"][0] > 0
    assert -4 <= last["low/target_min"][0] <= last["low/target_max"][0] <= 0
    assert evaluate.returncode == 0, evaluate.stderr[-2000:]
    (summary,) = outcome["eval"]["summaries"]
    assert outcome["eval"]["env"] == "door" and summary["episodes"] == 2
