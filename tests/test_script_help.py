"""Every command-line script in benchmarks/ and experiments/ answers `--help` (argparse and tyro
format the help lazily, so a bad help string only fails there)."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(
    p
    for folder in ("benchmarks", "experiments")
    for p in (ROOT / folder).glob("*.py")
    if 'if __name__ == "__main__":' in p.read_text()
)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_help_exits_cleanly(script: Path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [str(script), "--help"])
    monkeypatch.syspath_prepend(str(script.parent))  # as `python script.py` puts its folder first
    with pytest.raises(SystemExit) as exit_info:
        runpy.run_path(str(script), run_name="__main__")
    assert exit_info.value.code in (0, None)
    assert "usage" in capsys.readouterr().out.lower()


def test_every_script_is_checked():
    names = {p.name for p in SCRIPTS}
    assert {"door_env.py", "toy_env.py", "train_throughput.py", "toy_reproduction.py"} <= names
