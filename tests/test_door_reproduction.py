"""The door reproduction's rows parse into the door presets at equal env steps, and its report
(table with the paper's rows, curves, failed-episode positions) works from evaluated units."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from hrl4in_jax.train import parse

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
import door_reproduction as repro  # noqa: E402
import units  # noqa: E402


def test_every_row_is_its_preset_at_the_same_env_steps(tmp_path):
    steps = {}
    for name, row in repro.ROWS.items():
        argv = units.train_argv(repro.Args().unit(name), row, tmp_path / name)
        preset, config, _ = parse(argv)
        assert preset == row.preset and config.env.name == "door" and config.num_seeds == 5
        steps[name] = config.num_updates * config.num_envs * config.num_steps
    # 50M rounded down to whole updates: of 4096 × 128 (PPO, HRL4IN), of 64 × 1000 (HAC)
    assert set(steps.values()) == {49_807_360, 49_984_000} and steps["hac"] == 49_984_000


def test_final_base_xy_is_read_after_each_episodes_last_step():
    qpos = np.zeros((2, 4, 3))
    qpos[0, 2], qpos[1, 3] = [1.0, 2.0, 9.0], [3.0, 4.0, 9.0]
    records = {"traj/qpos": qpos, "length": np.array([2, 3])}
    np.testing.assert_array_equal(repro.final_base_xy(records, np.array([0, 1])), [[1, 2], [3, 4]])


def _summary(success, ret):
    return {
        "success_rate": success,
        "success_ci95": [max(0.0, success - 0.05), min(1.0, success + 0.05)],
        "episode_return": ret,
        "energy_saving": 0.4,
        "collision_steps": 3.0,
        "episode_length": 250.0,
        "failed_final_base_xy": [[1.0, 0.5], [1.2, -0.3]],
    }


def test_report_puts_the_papers_row_beside_ours(tmp_path):
    for name, per_seed in {"hrl4in": [(0.95, 60.0), (0.5, 20.0)], "ppo": [(0.0, -5.0)]}.items():
        folder = tmp_path / "evals" / name
        folder.mkdir(parents=True)
        sto = [_summary(*s) for s in per_seed]
        unit = {
            "preset": repro.ROWS[name].preset,
            "seeds": list(range(len(sto))),
            "stochastic": sto,
            "greedy": sto,
            "figures": {"scatter": "selector_scatter.png", "video": None},
            "figures_dir": f"units/{name}/seeds0-{len(sto) - 1}",
            "device": "cpu (jax test)",
            "train_summary": {"env_steps_per_seed": 49_971_200, "run_wall_s": 5.0},
            "curves": {
                "env_steps": [1, 2, 3],
                "success": np.linspace(0, 1, 3 * len(sto)).reshape(3, -1).tolist(),
                "episode_return": np.zeros((3, len(sto))).tolist(),
                "energy_saving": np.zeros((3, len(sto))).tolist(),
            },
        }
        (folder / "seeds0.json").write_text(json.dumps(unit))
    assert repro.main(repro.Args(rows=("hrl4in", "ppo"), out=str(tmp_path), report_only=True)) == 0
    text = (tmp_path / "table.md").read_text()
    assert "0.963 / 64.3 / 0.453" in text and "fails (no number)" in text
    data = json.loads((tmp_path / "table.json").read_text())["rows"]
    assert data["hrl4in"]["solved"] == 1 and data["hrl4in"]["best_seed"] == 0
    assert data["hrl4in"]["figures"]["dir"] == "units/hrl4in/seeds0-1"
    assert (tmp_path / "learning_curves.png").is_file()
    assert (tmp_path / "failed_final_positions.png").is_file()


def _hac_unit(seeds: int, metrics: tuple[str, ...]) -> dict:
    curves = {"env_steps": [10, 20, 30]}
    curves.update({m: np.full((3, seeds), 0.5).tolist() for m in metrics})
    return {"curves": curves}


def test_hac_diagnostics_draw_the_panels_every_unit_logged(tmp_path):
    logged = ("low/subgoal_hit_rate", "high/goal_hit_rate", "high/q_min", "high/q_max")
    row = {"units": [_hac_unit(2, logged), _hac_unit(1, logged + ("low/q_min",))]}
    assert repro.hac_diagnostics_figure(row, tmp_path / "diag.png")
    assert (tmp_path / "diag.png").stat().st_size > 0
    # "low/q_min" is in one unit only: its line is left out, the panel keeps the others
    row = {"units": [_hac_unit(1, ("success",))]}
    assert not repro.hac_diagnostics_figure(row, tmp_path / "none.png")
    assert not (tmp_path / "none.png").exists()


def test_training_curves_keep_every_metric_each_chunk_logs(tmp_path):
    lines = [
        {"update": 1, "env_steps": 8, "success": [0.0], "low/q_min": [-3.0], "once": 1},
        {"update": 2, "env_steps": 16, "success": [1.0], "low/q_min": [-2.0]},
        {"update": 2, "status": "complete"},  # not a chunk: no success
    ]
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    curves = units.training_curves(tmp_path)
    assert curves["env_steps"] == [8, 16] and curves["low/q_min"] == [[-3.0], [-2.0]]
    assert "once" not in curves and curves["success"] == [[0.0], [1.0]]
