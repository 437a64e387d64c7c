"""`benchmarks/return_runs.sh`: an unfinished run folder comes back with its latest checkpoint
only, split into parts under 16 MiB that reassemble into the folder."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "return_runs.sh"


def test_an_unfinished_unit_comes_back_in_parts_with_its_latest_checkpoint(tmp_path):
    unit = tmp_path / "runs" / "door_gpu" / "hrl4in" / "seeds0-0"
    for step in ("5", "10", "10.orbax-checkpoint-tmp-1"):
        (unit / "checkpoints" / step).mkdir(parents=True)
    latest = os.urandom(20_000_000)  # incompressible: two parts
    (unit / "checkpoints" / "10" / "state").write_bytes(latest)
    (unit / "checkpoints" / "5" / "state").write_bytes(b"old")
    (unit / "config.json").write_text("{}")
    done = tmp_path / "runs" / "door_gpu" / "ppo" / "seeds0-0"
    done.mkdir(parents=True)
    (done / "summary.json").write_text('{"status": "complete"}')
    out = tmp_path / "out"
    out.mkdir()
    command = f'source "{SCRIPT}" && return_unfinished_units runs/door_gpu'
    env = dict(os.environ, OUT=str(out))
    subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, check=True)
    parts = sorted(p.name for p in out.iterdir())
    assert parts == ["runs_hrl4in_seeds0-0.tgz.part0", "runs_hrl4in_seeds0-0.tgz.part1"]
    assert all((out / p).stat().st_size < 16 * 2**20 for p in parts)
    back = tmp_path / "back"
    back.mkdir()
    joined = b"".join((out / p).read_bytes() for p in parts)
    subprocess.run(["tar", "xz"], cwd=back, input=joined, check=True)
    got = back / "runs" / "door_gpu" / "hrl4in" / "seeds0-0"
    assert sorted(p.name for p in (got / "checkpoints").iterdir()) == ["10"]
    assert (got / "checkpoints" / "10" / "state").read_bytes() == latest
    assert (got / "config.json").exists()


def test_a_run_too_large_to_carry_back_is_named_and_not_returned(tmp_path):
    unit = tmp_path / "runs" / "door_check" / "big"
    (unit / "checkpoints" / "60").mkdir(parents=True)
    (unit / "checkpoints" / "60" / "state").write_bytes(os.urandom(3_000_000))
    out = tmp_path / "out"
    out.mkdir()
    command = f'source "{SCRIPT}" && return_run runs/door_check/big check_big'
    env = dict(os.environ, OUT=str(out), RETURN_LIMIT="2000000")
    done = subprocess.run(
        ["bash", "-c", command], cwd=tmp_path, env=env, check=True, capture_output=True, text=True
    )
    assert list(out.iterdir()) == []
    assert "runs/door_check/big not returned" in done.stderr
    assert "over the 2000000" in done.stderr
