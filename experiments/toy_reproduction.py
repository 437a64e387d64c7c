"""The paper's ToyEnv result, like for like: named rows (a preset plus flags), each trained for
the same env steps per seed, every seed evaluated on all 5184 starts, then one table.

Rows: the authors' released configuration (`authors`), the paper-table flat PPO (`ppo`) and
HRL4IN (`paper`), a ladder that adds one of our changes at a time to the authors'
configuration (`+smdp` … `+64-envs`), and flat PPO with the reward of the shaped rows. A unit
of work (`units.py`) is one row's seeds `first … first + n − 1`, trained together (vmapped)
into their own resumable run folder and evaluated into a small JSON file beside the table, so
units can run on different machines and calls:

    python experiments/toy_reproduction.py --rows authors ppo                 # train + evaluate
    python experiments/toy_reproduction.py --rows authors --first-seed 3 --num-seeds 1
    python experiments/toy_reproduction.py --rows authors ppo --report-only   # table, figures

A seed counts as solved when its policy succeeds from at least `--solved-threshold` of the 5184
starts (stochastic policy, as trained). Across seeds the table gives the interquartile mean with
a 95 % bootstrap interval (`hrl4in_jax.eval.aggregates`).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import jax
import numpy as np
import tyro
from units import Row, UnitArgs, curves_figure, iqm_text, run_rows, write_table

from hrl4in_jax import xla_flags
from hrl4in_jax.envs.toy import figures as toy_figures
from hrl4in_jax.envs.toy import layout
from hrl4in_jax.envs.toy.subgoals import SELECTOR_NAMES
from hrl4in_jax.eval.batch import evaluate_run
from hrl4in_jax.eval.run_loading import load_run
from hrl4in_jax.eval.summary import seed_records

RESULTS = Path(__file__).resolve().parent / "results" / "toy_like_for_like"
ENV_STEPS = 20_971_520  # per seed: 640 updates of 256 × 128, 2560 of 32 × 256 or 64 × 128
BASE_ONLY = SELECTOR_NAMES.index("base-only")


# Our changes, added to the authors' configuration one at a time (each row keeps the ones above).
LADDER = (
    ("+smdp", ("--hrl.hl-return", "smdp", "--hrl.hl.gamma", "0.99"), "HL γ 0.99 per env step"),
    ("+hl-lr", ("--hrl.hl.lr", "3e-4"), "HL lr 3e-4"),
    ("+shaping", ("--env.toy.shaped-reward",), "the authors' shaping Δφ/φ0"),
    ("+small-gru", ("--network.hidden-size", "64", "--network.gru-size", "64"), "GRU 64"),
    ("+std-decay", ("--hrl.subgoal-std-final", "0.25"), "subgoal std decayed to 0.25×"),
    (
        "+64-envs",
        ("--num-envs", "64", "--ppo.num-minibatches", "8", "--hrl.hl.num-minibatches", "8"),
        "64 envs × 128, 8 minibatches",
    ),
)


def _rows() -> dict[str, Row]:
    rows = {
        "authors": Row("HRL4IN", "toy-hrl4in", (), "the authors' released toy settings"),
        "paper": Row("HRL4IN", "toy-hrl4in-paper", (), "the paper table's hyperparameters"),
        "ppo": Row("flat PPO", "toy-ppo", (), "the paper table's hyperparameters"),
        "ppo+shaping": Row("flat PPO", "toy-ppo", ("--env.toy.shaped-reward",), "shaped Δφ/φ0"),
        "ppo+per-cell": Row(
            "flat PPO", "toy-ppo", ("--env.toy.shaping-per-cell", "0.1"), "our 0.1 per cell"
        ),
        "ours": Row("HRL4IN", "toy-hrl4in-decay", (), "our tuned preset, 0.1 per cell"),
    }
    flags, differs = (), []
    for name, more, what in LADDER:
        flags, differs = flags + more, differs + [what]
        rows[name] = Row("HRL4IN", "toy-hrl4in", flags, "; ".join(differs))
    return rows


ROWS = _rows()


@dataclasses.dataclass(frozen=True)
class Args(UnitArgs):
    """Which rows and seeds to train, and where to report."""

    rows: tuple[str, ...] = ("authors", "ppo")
    """Row names: authors, paper, ppo, ppo+shaping, ppo+per-cell, ours, +smdp, +hl-lr,
    +shaping, +small-gru, +std-decay, +64-envs."""
    num_seeds: int = 7
    total_env_steps: int = ENV_STEPS
    runs_dir: str = "runs/toy_reproduction"
    out: str = str(RESULTS)


def away_from_door_share(records: dict[str, np.ndarray], selector: int) -> float:
    """The share of steps taken from cells more than one cell from the door under `selector`."""
    counts = toy_figures.selector_counts_by_cell(records, len(SELECTOR_NAMES))  # [E, 11, 11]
    rows, cols = np.indices(counts.shape[1:])
    away = np.abs(rows - layout.DOOR_ROW) + np.abs(cols - layout.DOOR_COL) > 1
    total = counts[:, away].sum()
    return float(counts[selector][away].sum() / total) if total else float("nan")


def evaluate_unit(run_dir: Path) -> dict:
    """Every seed of one unit on all 5184 starts, stochastic and greedy: per-seed summaries,
    the base-only share away from the door, and (HRL4IN) the selector usage by cell."""
    run = load_run(run_dir)
    start = time.perf_counter()
    key = jax.random.PRNGKey(1)
    records, stochastic = evaluate_run(run, greedy=False, key=key, keep_trajectory=True)
    _, greedy = evaluate_run(run, greedy=True, key=key)
    for s, summary in enumerate(stochastic):
        one = seed_records(records, s)
        summary["base_only_away_from_door"] = away_from_door_share(one, BASE_ONLY)
        if run.config.algo == "hrl4in":
            usage = toy_figures.selector_usage_by_cell(one, len(SELECTOR_NAMES))
            summary["selector_usage_by_cell"] = usage.tolist()  # [E, 11, 11], NaN unvisited
    return {
        "preset": run.preset,
        "seeds": list(range(run.config.seed, run.config.seed + run.config.num_seeds)),
        "stochastic": stochastic,
        "greedy": greedy,
        "eval_s": time.perf_counter() - start,
        "device": f"{jax.devices()[0].device_kind} (jax {jax.__version__})",
    }


def ranked_seeds(per_seed: list[dict]) -> list[int]:
    """Seeds from best to worst: the highest success, then the shortest successful episodes."""
    keys = [(-s["success_rate"], np.nan_to_num(s["length_ratio"], nan=np.inf)) for s in per_seed]
    return sorted(range(len(keys)), key=keys.__getitem__)


def ratio_text(summary: dict) -> str:
    """A seed's × optimum, or what stands for it when none of its episodes succeeded."""
    ratio = summary["length_ratio"]
    return f"{ratio:.3f}×" if np.isfinite(ratio) else "no success"


def table(args: Args, results: dict[str, dict]) -> tuple[str, dict]:
    """The markdown table of the evaluated rows and its numbers."""
    header = (
        "| row | method | preset + flags (what differs) | seeds solved | success, IQM [95 % CI] "
        "| × optimum, IQM [95 % CI] | best seed: × optimum sampled, greedy | median seed: × "
        "optimum sampled, greedy | best seed: energy-saving, base-only away from the door "
        "| env steps per seed | training wall-clock |"
    )
    lines = [header, "|" + "---|" * 11]
    data = {}
    for name, r in results.items():
        row, sto, gre = ROWS[name], r["stochastic"], r["greedy"]
        success = [s["success_rate"] for s in sto]
        ratio = [s["length_ratio"] for s in sto]
        order = ranked_seeds(sto)
        best, median = order[0], order[len(order) // 2]
        solved = sum(s >= args.solved_threshold for s in success)
        pair = lambda i, a=sto, b=gre: f"{ratio_text(a[i])}, {ratio_text(b[i])}"
        flags = " ".join(row.flags)
        steps = ", ".join(f"{s:,}" for s in r["env_steps_per_seed"])
        lines.append(
            f"| `{name}` | {row.method} | `{row.preset}` {f'`{flags}`' if flags else ''} "
            f"({row.differs}) | {solved}/{len(sto)} | {iqm_text(success)} | "
            f"{iqm_text(ratio)} | {pair(best)} | {pair(median)} | "
            f"{sto[best]['energy_saving']:.3f}, {sto[best]['base_only_away_from_door']:.3f} | "
            f"{steps} | {r['wall_s']:.0f} s |"
        )
        data[name] = {
            "row": dataclasses.asdict(row),
            "seeds": r["seeds"],
            "solved": solved,
            "success_per_seed": success,
            "length_ratio_per_seed": ratio,
            "best_seed": r["seeds"][best],
            "median_seed": r["seeds"][median],
            "stochastic": sto,
            "greedy": gre,
            "env_steps_per_seed": r["env_steps_per_seed"],
            "wall_s": r["wall_s"],
            "devices": r["devices"],
        }
    devices = sorted({d for r in results.values() for d in r["devices"]})
    note = (
        f"\nSolved: success ≥ {args.solved_threshold} over all 5184 starts (stochastic policy). "
        "× optimum: the successful episodes' total length over the BFS optimum of the same "
        "starts (its IQM over the seeds with a success). Best and median seed: ranked by "
        "success, then by × optimum (sampled). "
        "Base-only away from the door: the share of the steps taken from cells more than one "
        f"cell from the door under base-only. Devices: {', '.join(devices)}.\n"
    )
    return "\n".join(lines) + "\n" + note, {"devices": devices, "rows": data}


def figures(results: dict[str, dict], out: Path) -> None:
    """Learning curves of every row (IQM over seeds with a bootstrap band), and the embodiment
    usage by cell of each HRL4IN row's best seed."""
    curves_figure(results, out / "learning_curves.png")
    for name, r in results.items():
        best = ranked_seeds(r["stochastic"])[0]
        usage = r["stochastic"][best].get("selector_usage_by_cell")
        if usage is not None:
            toy_figures.selector_heatmap(
                np.asarray(usage, np.float64),
                SELECTOR_NAMES,
                path=out / f"embodiment_{name.lstrip('+')}.png",
                title=f"{name}, seed {r['seeds'][best]}: P(selector) by cell, all 5184 starts",
            )


def report(args: Args, results: dict[str, dict], out: Path) -> str:
    """The table and figures of the evaluated rows; returns the table."""
    figures(results, out)
    return write_table(out, *table(args, results))


def main(args: Args) -> int:
    xla_flags.apply()  # before anything starts a jax backend
    return run_rows(args, ROWS, evaluate_unit, lambda results, out: report(args, results, out))


if __name__ == "__main__":
    sys.exit(main(tyro.cli(Args)))
