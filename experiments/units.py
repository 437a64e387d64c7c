"""Units of a reproduction: one table row's seeds trained together into their own resumable run
folder, then evaluated into a small JSON file, so that units can run on different machines and
calls and a table is made from the JSON files alone.

A row is a preset plus trainer flags (`Row`); a unit is seeds `first … first + n − 1` of a row,
in `RUNS/<row>/seeds<first>-<last>` and `OUT/evals/<row>/seeds<first>-<last>.json`. Each env's
reproduction script (`toy_reproduction.py`, `door_reproduction.py`) says what its units'
evaluation holds and makes its table.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hrl4in_jax import plots
from hrl4in_jax import train as trainer
from hrl4in_jax.eval.aggregates import bootstrap_interval, iqm
from hrl4in_jax.run.metrics_log import read_records


@dataclasses.dataclass(frozen=True)
class Row:
    """One table row: a learner (`method`) from a preset with trainer flags on top."""

    method: str
    preset: str
    flags: tuple[str, ...] = ()
    differs: str = ""
    """What differs from the configuration the row is compared with."""


@dataclasses.dataclass(frozen=True)
class Unit:
    """Seeds `first_seed … first_seed + num_seeds − 1` of one row, and how to train them."""

    row: str
    first_seed: int
    num_seeds: int
    total_env_steps: int
    stop_after_updates: int | None = None
    overrides: str = ""

    @property
    def name(self) -> str:
        return f"seeds{self.first_seed}-{self.first_seed + self.num_seeds - 1}"


@dataclasses.dataclass(frozen=True)
class UnitArgs:
    """The command line every reproduction script shares (each sets its own defaults)."""

    rows: tuple[str, ...] = ()
    """Row names (the script's `ROWS`)."""
    first_seed: int = 0
    num_seeds: int = 1
    """Seeds first_seed … first_seed + num_seeds − 1 of each row, trained together."""
    total_env_steps: int = 0
    """Per seed, the same for every row (rounded down to each preset's whole updates)."""
    runs_dir: str = "runs"
    out: str = "results"
    stop_after_updates: int | None = None
    """End each training invocation after this many updates (resume by running again)."""
    solved_threshold: float = 0.9
    report_only: bool = False
    overrides: str = ""
    """Extra trainer flags for every row, e.g. `--overrides="--num-envs 512"`."""

    def unit(self, row: str) -> Unit:
        return Unit(
            row,
            self.first_seed,
            self.num_seeds,
            self.total_env_steps,
            self.stop_after_updates,
            self.overrides,
        )


def run_rows(
    args: UnitArgs,
    rows: dict[str, Row],
    evaluate: Callable[[Path], dict],
    report: Callable[[dict[str, dict], Path], str],
) -> int:
    """The scripts' main: trains and evaluates each of `args.rows`' units (unless
    `--report-only`), then `report(results, out)` writes the table and figures from every
    evaluated unit of those rows and returns the table; the exit code."""
    unknown = [name for name in args.rows if name not in rows]
    if unknown:
        print(f"error: rows: unknown {unknown}; expected some of {list(rows)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        runs = Path(args.runs_dir)
        done = [run_unit(args.unit(n), rows[n], runs, out, evaluate) for n in args.rows]
        if not all(done):
            print("training not finished yet; run the same command again to resume")
            return 0
    per_seed = ("stochastic", "greedy")
    results = {n: r for n in args.rows if (r := row_results(out, n, per_seed)) is not None}
    if not results:
        print("nothing evaluated yet")
        return 0
    print(report(results, out))
    return 0


def write_table(out: Path, text: str, data: dict) -> str:
    """`table.md` and `table.json` in `out`; returns the text."""
    (out / "table.md").write_text(text)
    (out / "table.json").write_text(json.dumps(data, indent=2))
    return text


def train_argv(unit: Unit, row: Row, run_dir: Path) -> list[str]:
    """The trainer's arguments for `unit` (a resume when its run folder exists)."""
    flags = ["--progress", "lines", "--no-log-tensorboard", *shlex.split(unit.overrides)]
    if unit.stop_after_updates is not None:
        flags += ["--stop-after-updates", str(unit.stop_after_updates)]
    if (run_dir / "config.yaml").is_file():
        return ["--resume", str(run_dir), *flags]
    seeds = ["--seed", str(unit.first_seed), "--num-seeds", str(unit.num_seeds)]
    steps = ["--total-env-steps", str(unit.total_env_steps)]
    return [row.preset, *row.flags, *seeds, *steps, "--run-dir", str(run_dir), *flags]


def finished(run_dir: Path) -> bool:
    summary = run_dir / "summary.json"
    return summary.is_file() and json.loads(summary.read_text())["status"] == "complete"


def run_unit(
    unit: Unit, row: Row, runs_dir: Path, out: Path, evaluate: Callable[[Path], dict]
) -> bool:
    """Trains (or resumes) `unit`, and once its run is complete writes `evaluate(run_dir)` as
    its JSON file (with the training curves and summary added); True when evaluated."""
    run_dir = runs_dir / unit.row / unit.name
    if not finished(run_dir):
        code = trainer.main(train_argv(unit, row, run_dir))
        if code != 0:
            raise SystemExit(f"{unit.row}: the trainer stopped with exit code {code}")
    if not finished(run_dir):
        return False
    result = evaluate(run_dir)
    result["train_summary"] = json.loads((run_dir / "summary.json").read_text())
    result["curves"] = training_curves(run_dir)
    path = out / "evals" / unit.row / f"{unit.name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    return True


CURVE_METRICS = ("success", "episode_return", "energy_saving")


def training_curves(run_dir: Path) -> dict[str, list]:
    """Per chunk of `metrics.jsonl`: env steps and every metric that each chunk logs (per seed;
    `CURVE_METRICS` are the ones every row's figure shows)."""
    records = [r for r in read_records(run_dir / "metrics.jsonl") if "success" in r]
    names = set.intersection(*(set(r) for r in records)) if records else set()
    curves = {"env_steps": [r["env_steps"] for r in records]}
    curves.update({m: [r[m] for r in records] for m in sorted(names - {"env_steps"})})
    return curves


def row_results(out: Path, name: str, per_seed: tuple[str, ...]) -> dict | None:
    """A row's evaluated units merged, seeds in order: the lists named in `per_seed` joined,
    plus env steps per seed, training wall-clock, devices and the units themselves (None when
    no unit of the row is evaluated yet)."""
    paths = sorted((out / "evals" / name).glob("*.json"))
    units = sorted((json.loads(p.read_text()) for p in paths), key=lambda u: u["seeds"][0])
    if not units:
        return None
    merged = {k: sum((u[k] for u in units), []) for k in ("seeds", *per_seed)}
    merged["env_steps_per_seed"] = sorted({u["train_summary"]["env_steps_per_seed"] for u in units})
    merged["wall_s"] = sum(u["train_summary"].get("run_wall_s", 0.0) for u in units)
    merged["devices"] = sorted({u["device"] for u in units})
    merged["units"] = units
    return merged


def iqm_text(values: list[float]) -> str:
    """`IQM [low, high]` over seeds (95 % bootstrap interval), NaNs dropped."""
    x = np.asarray(values, np.float64)
    lo, hi = bootstrap_interval(x)
    return f"{iqm(x[np.isfinite(x)]):.3f} [{lo:.3f}, {hi:.3f}]"


def curves_figure(results: dict[str, dict], path: Path) -> None:
    """Training curves of every row (IQM over seeds with a bootstrap band), one panel per
    metric that every row logs."""
    units = [u for r in results.values() for u in r["units"]]
    metrics = [m for m in CURVE_METRICS if all(m in u["curves"] for u in units)]
    curves = {m: {name: row_curve(r, m) for name, r in results.items()} for m in metrics}
    plots.curves_figure(curves, path=path)


def row_curve(row: dict, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """A row's `metric` over training: env steps `[n]` and values `[n, seeds]`, its units'
    seeds side by side over the points all of them logged."""
    n = min(len(u["curves"]["env_steps"]) for u in row["units"])
    steps = np.asarray(row["units"][0]["curves"]["env_steps"][:n], np.float64)
    per_unit = [np.asarray(u["curves"][metric][:n], np.float64) for u in row["units"]]
    return steps, np.concatenate([v.reshape(n, -1) for v in per_unit], axis=1)
