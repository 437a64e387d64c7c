"""The paper's door-env experiment: HRL4IN, flat PPO, the four ablations and HAC, each row's
seeds trained for the same env steps (rounded down to each preset's whole updates), each seed
evaluated on `--episodes` episodes, then one table with the paper's row beside ours.

Each unit (`units.py`: one row's seeds, vmapped in one program, with its own resumable run
folder) is trained, then evaluated into a small JSON file; the unit's best seed also gets its
figures (the top-down selector scatter of 100 episodes, a four-phase trajectory, an MP4 with
its subgoals) and its policy file (`hrl4in_jax.load_policy`) in `OUT/units/<row>/<unit>/`.
The MP4 needs an OpenGL backend chosen before MuJoCo loads (`MUJOCO_GL=egl` on a GPU machine,
`osmesa` on a CPU); without one the unit records why and goes on. A table is made from the
JSON files alone:

    python experiments/door_reproduction.py --rows hrl4in ppo                 # train + evaluate
    python experiments/door_reproduction.py --rows hrl4in --first-seed 2 --num-seeds 3
    python experiments/door_reproduction.py --rows hrl4in ppo --report-only   # table, figures

A seed counts as solved when its success over the evaluation episodes (sampled, as trained) is
at least `--solved-threshold`. Across seeds the table gives the interquartile mean with a 95 %
bootstrap interval; the best seed's success has its Wilson interval.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import jax
import numpy as np
import tyro
from matplotlib.figure import Figure
from units import Row, UnitArgs, curves_figure, iqm_text, row_curve, run_rows, write_table

from hrl4in_jax import plots, save_policy, xla_flags
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import figures as door_figures
from hrl4in_jax.envs.door.ids import DoorIds
from hrl4in_jax.envs.figure_style import SELECTOR_COLORS, save
from hrl4in_jax.eval.batch import evaluate_run, take_seed
from hrl4in_jax.eval.policies import policy_params
from hrl4in_jax.eval.run_loading import load_run
from hrl4in_jax.eval.summary import seed_records

RESULTS = Path(__file__).resolve().parent / "results" / "door"
SCATTER_EPISODES = 100

ROWS = {
    "hrl4in": Row("HRL4IN", "door-hrl4in", (), "the authors' door script; 4096 envs, HL lr 1e-4"),
    "ppo": Row("flat PPO", "door-ppo", (), "the paper table; door-hrl4in's reward and env steps"),
    "no-selector": Row("HRL4IN", "door-hrl4in-no-selector", (), "always base+arm"),
    "no-energy": Row("HRL4IN", "door-hrl4in-no-energy", (), "r_energy weight 0"),
    "no-collision": Row("HRL4IN", "door-hrl4in-no-collision", (), "r_collision weight 0"),
    "no-progress": Row("HRL4IN", "door-hrl4in-no-progress", (), "r_progress weight 0"),
    "hac": Row("HAC", "door-hac", (), "the HAC spec's parity settings, no depth"),
}
# The paper's Interactive Gibson results (success, reward, energy-saving); flat PPO and HAC
# are reported there as failing, without numbers.
PAPER = {
    "hrl4in": (0.963, 64.3, 0.453),
    "no-selector": (0.912, 61.5, 0.0),
    "no-energy": (0.934, 63.4, 0.235),
    "no-collision": (0.0, 9.0, 0.421),
    "no-progress": (0.0, -1.2, 0.498),
}


@dataclasses.dataclass(frozen=True)
class Args(UnitArgs):
    """Which rows and seeds to train, and where to report."""

    rows: tuple[str, ...] = ("hrl4in", "ppo")
    """Row names: hrl4in, ppo, no-selector, no-energy, no-collision, no-progress, hac."""
    num_seeds: int = 5
    total_env_steps: int = 50_000_000
    episodes: int = 512
    """Evaluation episodes per seed (sampled policy)."""
    runs_dir: str = "runs/door_reproduction"
    out: str = str(RESULTS)


def ranked_seeds(per_seed: list[dict]) -> list[int]:
    """Seeds from best to worst: the highest success, then the highest return."""
    keys = [(-s["success_rate"], -s["episode_return"]) for s in per_seed]
    return sorted(range(len(keys)), key=keys.__getitem__)


def final_base_xy(records: dict[str, np.ndarray], base_qpos: np.ndarray) -> np.ndarray:
    """`[N, 2]` each episode's base xy after its last step (from `traj/qpos`)."""
    qpos = np.asarray(records["traj/qpos"])  # [N, T + 1, nq]
    last = np.asarray(records["length"])  # steps taken; qpos[:, length] is after the last
    return qpos[np.arange(qpos.shape[0]), last][:, base_qpos]


def best_seed_figures(records: dict[str, np.ndarray], folder: Path) -> dict[str, str | None]:
    """The selector scatter of the first `SCATTER_EPISODES` episodes, the four-phase figure of
    the first successful episode (else the first) and its MP4; paths relative to `folder`
    (None where a figure could not be made, with the reason in `video_error`)."""
    folder.mkdir(parents=True, exist_ok=True)
    scatter = {k: v[:SCATTER_EPISODES] for k, v in records.items()}
    door_figures.selector_scatter(scatter, path=folder / "selector_scatter.png")
    solved = np.flatnonzero(records["success"])
    episode = int(solved[0]) if solved.size else 0
    door_figures.phase_trajectory(records, episode, path=folder / "trajectory.png")
    made = {"scatter": "selector_scatter.png", "trajectory": "trajectory.png", "episode": episode}
    try:
        from hrl4in_jax.envs.door.video import render_episode

        render_episode(records, episode, folder / "episode.mp4")
        made["video"] = "episode.mp4"
    except Exception as e:  # offscreen GL or ffmpeg missing on this machine: report, go on
        made["video"], made["video_error"] = None, f"{type(e).__name__}: {e}"[:300]
    return made


def evaluate_unit(run_dir: Path, episodes: int, out: Path) -> dict:
    """Every seed of one unit on `episodes` sampled episodes (and greedy ones): per-seed
    summaries, the final base xy of failed episodes, and the best seed's figures."""
    run = load_run(run_dir)
    start = time.perf_counter()
    key = jax.random.PRNGKey(1)
    records, stochastic = evaluate_run(
        run, greedy=False, episodes=episodes, key=key, keep_trajectory=True
    )
    _, greedy = evaluate_run(run, greedy=True, episodes=episodes, key=key)
    base_xy = np.asarray(DoorIds.resolve(door_figures.world_model()).base_qpos[:2])
    for s, summary in enumerate(stochastic):
        one = seed_records(records, s)
        failed = ~np.asarray(one["success"], bool)
        summary["failed_final_base_xy"] = final_base_xy(one, base_xy)[failed].tolist()
    best = ranked_seeds(stochastic)[0]
    seeds = list(range(run.config.seed, run.config.seed + run.config.num_seeds))
    folder = out / "units" / run_dir.parent.name / run_dir.name
    figures = best_seed_figures(seed_records(records, best), folder)
    params = policy_params(run.config, take_seed(run.train_state, best))
    save_policy(folder / "policy.npz", run.config, params)
    figures["policy"] = "policy.npz"
    return {
        "preset": run.preset,
        "seeds": seeds,
        "stochastic": stochastic,
        "greedy": greedy,
        "best_seed": seeds[best],
        "figures": figures,
        "figures_dir": str(folder.relative_to(out)),
        "eval_s": time.perf_counter() - start,
        "device": f"{jax.devices()[0].device_kind} (jax {jax.__version__})",
    }


def table(args: Args, results: dict[str, dict]) -> tuple[str, dict]:
    """The markdown table of the evaluated rows, the paper's numbers beside, and its data."""
    header = (
        "| row | method | preset (what differs) | seeds solved | success, IQM [95 % CI] | "
        "best seed: success [Wilson 95 %] | return | energy-saving | collision steps | "
        "episode length | greedy success | paper: success / reward / energy-saving | "
        "env steps per seed | training wall-clock |"
    )
    lines = [header, "|" + "---|" * 14]
    data = {}
    for name, r in results.items():
        row, sto, gre = ROWS[name], r["stochastic"], r["greedy"]
        success = [s["success_rate"] for s in sto]
        best = ranked_seeds(sto)[0]
        b = sto[best]
        lo, hi = b["success_ci95"]
        holder = next(u for u in r["units"] if r["seeds"][best] in u["seeds"])
        solved = sum(s >= args.solved_threshold for s in success)
        paper = " / ".join(f"{v:g}" for v in PAPER[name]) if name in PAPER else "fails (no number)"
        steps = ", ".join(f"{s:,}" for s in r["env_steps_per_seed"])
        lines.append(
            f"| `{name}` | {row.method} | `{row.preset}` ({row.differs}) | {solved}/{len(sto)} | "
            f"{iqm_text(success)} | {b['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] | "
            f"{b['episode_return']:.1f} | {b['energy_saving']:.3f} | "
            f"{b.get('collision_steps', float('nan')):.1f} | {b['episode_length']:.0f} | "
            f"{gre[best]['success_rate']:.3f} | {paper} | {steps} | {r['wall_s']:.0f} s |"
        )
        data[name] = {
            "row": dataclasses.asdict(row),
            "seeds": r["seeds"],
            "solved": solved,
            "success_per_seed": success,
            "best_seed": r["seeds"][best],
            # the best seed of the unit holding it: the row's best seed
            "figures": {"dir": holder["figures_dir"], **holder["figures"]},
            "stochastic": sto,
            "greedy": gre,
            "paper": PAPER.get(name),
            "env_steps_per_seed": r["env_steps_per_seed"],
            "wall_s": r["wall_s"],
            "devices": r["devices"],
        }
    devices = sorted({d for r in results.values() for d in r["devices"]})
    note = (
        f"\nSolved: success ≥ {args.solved_threshold} over {args.episodes} sampled episodes. "
        "Best seed: the highest success, then the highest return; its return, energy-saving, "
        "collision steps and length are means over its episodes. The paper's numbers are on "
        "Interactive Gibson with its JR2 robot; ours on the MJX door env "
        f"(door env version {C.ENV_VERSION}). Devices: {', '.join(devices)}.\n"
    )
    return "\n".join(lines) + "\n" + note, {"devices": devices, "rows": data}


def failed_positions_figure(results: dict[str, dict], path: Path) -> None:
    """Where the failed episodes of each row's best seed ended (the base's final xy)."""
    fig = Figure(figsize=(6.5, 4.6), layout="constrained")
    ax = fig.subplots()
    door_figures.draw_layout(ax)
    for i, (name, r) in enumerate(results.items()):
        best = ranked_seeds(r["stochastic"])[0]
        xy = np.asarray(r["stochastic"][best]["failed_final_base_xy"], np.float64).reshape(-1, 2)
        color = SELECTOR_COLORS[i % len(SELECTOR_COLORS)]
        ax.scatter(xy[:, 0], xy[:, 1], s=8, color=color, label=f"{name} ({len(xy)} failed)")
    ax.legend(fontsize=8)
    ax.set_title("final base position of the best seed's failed episodes", fontsize=9)
    save(fig, path)


# Panels of the HAC diagnostics figure: {panel: {line label: logged metric}}
HAC_PANELS = {
    "subgoal / goal hit rate": {
        "level 0 subgoals": "low/subgoal_hit_rate",
        "level 1 goals": "high/goal_hit_rate",
        "level 1 penalised": "high/penalty_rate",
    },
    "share of replay with hindsight goals": {
        "level 0": "low/share_hindsight_goal",
        "level 1": "high/share_hindsight_goal",
    },
    "share with reward 0": {
        "level 1, real goals": "high/zero_reward_real_goal",
        "level 1, hindsight goals": "high/zero_reward_hindsight_goal",
    },
    "goal's distance from its sequence start": {
        "level 1, real": "high/goal_from_start_real",
        "level 1, hindsight": "high/goal_from_start_hindsight",
    },
    "Q range": {
        "level 0 min": "low/q_min",
        "level 0 max": "low/q_max",
        "level 1 min": "high/q_min",
        "level 1 max": "high/q_max",
    },
}


def hac_diagnostics_figure(row: dict, path: Path) -> bool:
    """HAC's diagnostics over training (IQM over seeds), one panel per `HAC_PANELS` entry with
    the metrics every unit logged; False when none was."""
    panels = {}
    for panel, lines in HAC_PANELS.items():
        logged = {
            label: row_curve(row, m)
            for label, m in lines.items()
            if all(m in u["curves"] for u in row["units"])
        }
        if logged:
            panels[panel] = logged
    if panels:
        plots.curves_figure(panels, path=path)
    return bool(panels)


def report(args: Args, results: dict[str, dict], out: Path) -> str:
    """The table and figures of the evaluated rows; returns the table."""
    curves_figure(results, out / "learning_curves.png")
    failed_positions_figure(results, out / "failed_final_positions.png")
    if "hac" in results:
        hac_diagnostics_figure(results["hac"], out / "hac_diagnostics.png")
    return write_table(out, *table(args, results))


def main(args: Args) -> int:
    xla_flags.apply()  # before anything starts a jax backend
    evaluate = lambda run_dir: evaluate_unit(run_dir, args.episodes, Path(args.out))
    return run_rows(args, ROWS, evaluate, lambda results, out: report(args, results, out))


if __name__ == "__main__":
    sys.exit(main(tyro.cli(Args)))
