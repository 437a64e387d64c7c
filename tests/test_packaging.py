"""The built wheel works on its own: env code and MJCF assets installed under `hrl4in_jax`."""

import json
import os
import shutil
import site
import subprocess
import sys
import tomllib
from pathlib import Path

import background
import pytest

ROOT = Path(__file__).resolve().parents[1]

# Run with `python -S` (no .pth files, so not the editable install's finder) in a folder outside
# the source tree, with only the wheel's target folder and the installed dependencies on the path.
CHECK = """
import json, pathlib, sys
import jax, jax.numpy as jnp, mujoco
target = pathlib.Path(sys.argv[1]).resolve()
import hrl4in_jax, hrl4in_jax.envs.toy as toy, hrl4in_jax.mjcf as mjcf
for module in (hrl4in_jax, toy, mjcf):
    assert target in pathlib.Path(module.__file__).resolve().parents, module.__file__
env = toy.ToyEnv()
state = env.step(env.reset(jax.random.key(0)), jnp.array([3, 0]))
assert int(state.env_state.step_count) == 1 and state.obs["sensor"].shape == (4,)
xmls = sorted(p.name for p in pathlib.Path(mjcf.__file__).parent.glob("*.xml"))
bodies = {name: mujoco.MjModel.from_xml_path(str(mjcf.path(name))).nbody for name in xmls}
try:
    mjcf.path("no_such_asset.xml")
    raise AssertionError("mjcf.path accepted an unknown asset")
except FileNotFoundError as e:
    assert all(name in str(e) for name in xmls), str(e)
print(json.dumps(bodies))
"""


def _copy_sources(dest: Path) -> Path:
    """The files the build needs (pyproject's package-dir folders), without caches or builds."""
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    folders = {Path(p).parts[0] for p in pyproject["tool"]["setuptools"]["package-dir"].values()}
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for folder in sorted(folders):
        shutil.copytree(ROOT / folder, dest / folder, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, dest / name)
    return dest


def _run(args: list[str], **kwargs) -> subprocess.CompletedProcess:
    out = background.run(args, 300, **kwargs)
    if out.returncode:
        pytest.fail(f"{' '.join(args[:4])} … failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}")
    return out


@background.job
def installed_wheel(folder: Path) -> subprocess.CompletedProcess:
    """Builds the wheel, installs it into a folder of its own and runs `CHECK` from elsewhere."""
    sources = _copy_sources(folder / "sources")
    dist, target, elsewhere = folder / "dist", folder / "target", folder / "elsewhere"
    elsewhere.mkdir()
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    _run([*pip, "wheel", str(sources), "--no-deps", "-w", str(dist)])
    (wheel,) = dist.glob("hrl4in_jax-*.whl")
    _run([*pip, "install", "--no-deps", "--target", str(target), str(wheel)])

    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env["PYTHONPATH"] = os.pathsep.join([str(target), *site.getsitepackages()])
    return _run([sys.executable, "-S", "-c", CHECK, str(target)], cwd=elsewhere, env=env)


def test_wheel_installs_and_works_without_the_source_tree():
    out = installed_wheel.result()
    bodies = json.loads(out.stdout.strip().splitlines()[-1])
    assert bodies, "no MJCF asset installed"
    assert all(n > 1 for n in bodies.values()), bodies
