"""The toy reproduction's rows parse into the configs they claim, at equal env steps, and its
report (aggregates, table, figures) works from evaluated units alone."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hrl4in_jax.train import parse

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
import toy_reproduction as repro  # noqa: E402
import units  # noqa: E402


def _config(name: str, tmp_path: Path):
    unit = repro.Args(rows=(name,)).unit(name)
    return parse(units.train_argv(unit, repro.ROWS[name], tmp_path / name))[1]


def _flat(config) -> dict:
    out = {}

    def walk(prefix, x):
        if dataclasses.is_dataclass(x):
            for f in dataclasses.fields(x):
                walk(f"{prefix}{f.name}.", getattr(x, f.name))
        else:
            out[prefix[:-1]] = x

    walk("", config)
    return out


def test_every_row_trains_the_same_env_steps_per_seed(tmp_path):
    for name in repro.ROWS:
        c = _config(name, tmp_path)
        assert c.num_updates * c.num_envs * c.num_steps == repro.ENV_STEPS, name
        assert c.num_seeds == 7 and c.seed == 0


def test_each_ladder_row_adds_exactly_its_change(tmp_path):
    want = {
        "+smdp": {"hrl.hl_return", "hrl.hl.gamma"},
        "+hl-lr": {"hrl.hl.lr"},
        "+shaping": {"env.toy.shaped_reward"},
        "+small-gru": {"network.hidden_size", "network.gru_size"},
        "+std-decay": {"hrl.subgoal_std_final"},
        "+64-envs": {"num_envs", "ppo.num_minibatches", "hrl.hl.num_minibatches"},
    }
    previous = _flat(_config("authors", tmp_path))
    assert [name for name, *_ in repro.LADDER] == list(want)
    for name, fields in want.items():
        now = _flat(_config(name, tmp_path))
        assert {k for k in now if now[k] != previous[k]} == fields, name
        previous = now
    shaped = _flat(_config("ppo+shaping", tmp_path))
    assert shaped["env.toy.shaped_reward"] and shaped["algo"] == "ppo"


def test_away_from_door_share_counts_steps_by_cell():
    # two episodes of 3 steps: base-only at (1, 1) twice, base+arm at the door's left (5, 4)
    records = {
        "traj/row": np.array([[1, 1, 5], [5, 5, 5]]),
        "traj/col": np.array([[1, 1, 4], [4, 5, 6]]),
        "traj/selector": np.array([[0, 0, 2], [2, 2, -1]]),  # -1: after the episode's end
    }
    assert repro.away_from_door_share(records, repro.BASE_ONLY) == 1.0
    records["traj/selector"][0, 1] = 2
    assert repro.away_from_door_share(records, repro.BASE_ONLY) == 0.5


def _unit(seeds, success, ratio, with_usage):
    summaries = []
    for s, r in zip(success, ratio, strict=True):
        summary = {"success_rate": s, "length_ratio": r, "energy_saving": 0.4}
        summary["base_only_away_from_door"] = 0.8
        if with_usage:
            summary["selector_usage_by_cell"] = np.full((3, 11, 11), 1 / 3).tolist()
        summaries.append(summary)
    k = 4
    return {
        "preset": "toy-hrl4in",
        "seeds": seeds,
        "stochastic": summaries,
        "greedy": [dict(s, length_ratio=s["length_ratio"] - 0.05) for s in summaries],
        "train_summary": {"env_steps_per_seed": repro.ENV_STEPS, "run_wall_s": 10.0},
        "device": "cpu (jax test)",
        "curves": {
            "env_steps": list(range(1, k + 1)),
            "success": np.linspace(0, 1, k * len(seeds)).reshape(k, -1).tolist(),
            "episode_return": np.zeros((k, len(seeds))).tolist(),
        },
    }


def test_report_merges_units_into_one_row_per_name(tmp_path):
    evals = tmp_path / "evals"
    units = {
        "authors": [([0, 1], [1.0, 0.2], [1.3, np.nan]), ([2], [0.95], [1.2])],
        "ppo": [([0, 1, 2], [1.0, 0.0, 0.0], [1.1, np.nan, np.nan])],
    }
    for name, parts in units.items():
        (evals / name).mkdir(parents=True)
        for seeds, success, ratio in parts:
            unit = _unit(seeds, success, ratio, with_usage=name == "authors")
            (evals / name / f"seeds{seeds[0]}-{seeds[-1]}.json").write_text(json.dumps(unit))
    args = repro.Args(rows=("authors", "ppo"), out=str(tmp_path), report_only=True)
    assert repro.main(args) == 0
    data = json.loads((tmp_path / "table.json").read_text())["rows"]
    assert data["authors"]["seeds"] == [0, 1, 2] and data["authors"]["solved"] == 2
    assert data["authors"]["best_seed"] == 0 and data["authors"]["median_seed"] == 2
    text = (tmp_path / "table.md").read_text()
    assert "| `authors` | HRL4IN |" in text and "2/3" in text
    assert "nan" not in text and "no success" in text  # ppo's median seed never succeeded
    assert (tmp_path / "learning_curves.png").is_file()
    assert (tmp_path / "embodiment_authors.png").is_file()


def test_unknown_row_is_one_clear_error(capsys):
    assert repro.main(repro.Args(rows=("nope",), report_only=True)) == 2
    assert "rows: unknown ['nope']" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["authors", "ppo"])
def test_resume_argv_when_the_unit_folder_exists(tmp_path, name):
    run_dir = tmp_path / name
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text("")
    argv = units.train_argv(repro.Args().unit(name), repro.ROWS[name], run_dir)
    assert argv[:2] == ["--resume", str(run_dir)]
