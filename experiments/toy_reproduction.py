"""The paper's ToyEnv result: 7 seeds of HRL4IN and 7 of flat PPO, each group one vmapped program.

Trains both groups through the trainer (resumable run folders; `--stop-after-updates` time-boxes
an invocation and the next one resumes), evaluates every seed on all 5184 starts, and writes a
table (`table.md`, `table.json`) and figures (learning curves with a 95 % band across seeds, the
best HRL4IN seed's embodiment-usage heatmap and a trajectory with its subgoals) into `--out`:

    python experiments/toy_reproduction.py                       # train (or resume) + report
    python experiments/toy_reproduction.py --report-only         # report from existing runs

A seed counts as solved when its policy succeeds from at least `--solved-threshold` of the 5184
starts (stochastic policy, as trained).
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path

import jax
import numpy as np
import tyro

from hrl4in_jax import plots
from hrl4in_jax import train as trainer
from hrl4in_jax.envs.toy import figures as toy_figures
from hrl4in_jax.envs.toy.subgoals import SELECTOR_NAMES
from hrl4in_jax.eval.batch import evaluate_run
from hrl4in_jax.eval.run_loading import load_run
from hrl4in_jax.eval.summary import seed_records

RESULTS = Path(__file__).resolve().parent / "results" / "toy"
FOLDERS = {"HRL4IN": "hrl4in", "flat PPO": "ppo"}  # run folder per method


@dataclasses.dataclass(frozen=True)
class Args:
    """What to train and where to report."""

    hrl_preset: str = "toy-hrl4in"
    ppo_preset: str = "toy-ppo"
    num_seeds: int = 7
    total_env_steps: int | None = None
    """Per seed, for both methods; default: each preset's own budget."""
    hrl_env_steps: int | None = None
    """Per seed, HRL4IN only (overrides total_env_steps)."""
    ppo_env_steps: int | None = None
    """Per seed, flat PPO only (overrides total_env_steps)."""
    runs_dir: str = "runs/toy_reproduction"
    out: str = str(RESULTS)
    stop_after_updates: int | None = None
    """End each training invocation after this many updates (resume by running again)."""
    solved_threshold: float = 0.9
    report_only: bool = False
    overrides: str = ""
    """Extra trainer flags for both methods, e.g. `--overrides "--num-envs 512"`."""


def train_group(args: Args, name: str, preset: str) -> bool:
    """Trains (or resumes) one group; True when its run has finished all updates."""
    run_dir = Path(args.runs_dir) / FOLDERS[name]
    flags = ["--progress", "lines", "--no-log-tensorboard", *shlex.split(args.overrides)]
    if args.stop_after_updates is not None:
        flags += ["--stop-after-updates", str(args.stop_after_updates)]
    if (run_dir / "config.yaml").is_file():
        argv = ["--resume", str(run_dir), *flags]
    else:
        argv = [preset, "--num-seeds", str(args.num_seeds), "--run-dir", str(run_dir), *flags]
        steps = {"HRL4IN": args.hrl_env_steps, "flat PPO": args.ppo_env_steps}[name]
        steps = args.total_env_steps if steps is None else steps
        if steps is not None:
            argv += ["--total-env-steps", str(steps)]
    if not _finished(run_dir):
        code = trainer.main(argv)
        if code != 0:
            raise SystemExit(f"{name}: the trainer stopped with exit code {code}")
    return _finished(run_dir)


def _finished(run_dir: Path) -> bool:
    summary = run_dir / "summary.json"
    return summary.is_file() and json.loads(summary.read_text())["status"] == "complete"


def evaluate_group(args: Args, name: str) -> dict:
    """Every seed on all 5184 starts, stochastic and greedy; per-seed summaries."""
    run = load_run(Path(args.runs_dir) / FOLDERS[name])
    start = time.perf_counter()
    records, stochastic = evaluate_run(
        run, greedy=False, key=jax.random.PRNGKey(1), keep_trajectory=True
    )
    _, greedy = evaluate_run(run, greedy=True, key=jax.random.PRNGKey(1))
    summary = json.loads((Path(args.runs_dir) / FOLDERS[name] / "summary.json").read_text())
    return {
        "preset": run.preset,
        "stochastic": stochastic,
        "greedy": greedy,
        "train_summary": summary,
        "eval_s": time.perf_counter() - start,
        "records": records,  # stochastic, leaves [seeds, 5184, ...]
    }


def best_seed(per_seed: list[dict]) -> int:
    """The seed with the highest success; among equals, the shortest successful episodes."""
    keys = [(-s["success_rate"], np.nan_to_num(s["success_length"], nan=np.inf)) for s in per_seed]
    return min(range(len(keys)), key=keys.__getitem__)


def figures(args: Args, groups: dict[str, dict], out: Path) -> None:
    """Learning curves of both groups, and the best HRL4IN seed's embodiment heatmap and one
    trajectory with its subgoals (a start in the left room, solved)."""
    runs = {name: Path(args.runs_dir) / FOLDERS[name] for name in groups}
    plots.learning_curves(runs, ("success", "episode_return"), path=out / "learning_curves.png")
    hrl = groups["HRL4IN"]
    best = best_seed(hrl["stochastic"])
    records = seed_records(hrl["records"], best)
    usage = toy_figures.selector_usage_by_cell(records)
    title = f"HRL4IN seed {best}: P(selector) by cell over all 5184 starts"
    toy_figures.selector_heatmap(
        usage, SELECTOR_NAMES, path=out / "embodiment_heatmap.png", title=title
    )
    solved = np.flatnonzero(records["success"])
    if solved.size:
        episode = int(solved[0])
        toy_figures.toy_trajectory_phases(
            records, episode, SELECTOR_NAMES, path=out / "trajectory.png"
        )


def table(args: Args, groups: dict[str, dict]) -> tuple[str, dict]:
    """The headline table (markdown) and its numbers."""
    rows, data = [], {}
    device = f"{jax.devices()[0].device_kind} (jax {jax.__version__})"
    header = (
        "| method | preset | seeds solved | best seed: success | best seed: episode length "
        "(× optimum) | greedy best: success, length (× optimum) | env steps per seed | "
        "training wall-clock (all seeds) |"
    )
    rows.append(header)
    rows.append("|" + "---|" * 8)
    for name, g in groups.items():
        success = np.array([s["success_rate"] for s in g["stochastic"]])
        solved = int(np.sum(success >= args.solved_threshold))
        best = best_seed(g["stochastic"])
        b, gb = g["stochastic"][best], g["greedy"][best]
        train = g["train_summary"]
        wall_s = train.get("run_wall_s", train["wall_s"])  # all invocations of a resumed run
        rows.append(
            f"| {name} | `{g['preset']}` | {solved}/{len(success)} | {b['success_rate']:.3f} | "
            f"{b['success_length']:.2f} ({b['length_ratio']:.3f}×) | "
            f"{gb['success_rate']:.3f}, {gb['success_length']:.2f} "
            f"({gb['length_ratio']:.3f}×) | {train['env_steps_per_seed']:,} | "
            f"{wall_s:.0f} s |"
        )
        data[name] = {
            "preset": g["preset"],
            "solved": solved,
            "seeds": len(success),
            "success_per_seed": success.tolist(),
            "length_ratio_per_seed": [s["length_ratio"] for s in g["stochastic"]],
            "best_seed": best,
            "best": b,
            "best_greedy": gb,
            "env_steps_per_seed": train["env_steps_per_seed"],
            "wall_s": wall_s,
        }
    note = (
        f"\nSolved: success ≥ {args.solved_threshold} over all 5184 starts (stochastic policy). "
        f"Episode length over successful episodes; × optimum is the ratio to the BFS optimum "
        f"over the same starts. Best seed: the highest success, ties broken by the shorter "
        f"episodes. Device: {device}.\n"
    )
    return "\n".join(rows) + "\n" + note, {"device": device, "groups": data}


def main(args: Args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = {"HRL4IN": args.hrl_preset, "flat PPO": args.ppo_preset}
    if not args.report_only:
        done = [train_group(args, name, preset) for name, preset in names.items()]
        if not all(done):
            print("training not finished yet; run the same command again to resume")
            return 0
    groups = {name: evaluate_group(args, name) for name in names}
    text, data = table(args, groups)
    (out / "table.md").write_text(text)
    (out / "table.json").write_text(json.dumps(data, indent=2))
    figures(args, groups, out)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(tyro.cli(Args)))
