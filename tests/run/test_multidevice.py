"""Training on a mesh of 4 CPU devices equals 1 device up to float reduction order.

Runs `multidevice_main.py` in a subprocess with `--xla_force_host_platform_device_count=4`
(the device count is fixed when jax starts), a background job (`tests/background.py`).
Tolerance: 1e-5 absolute on every train-state leaf and metric after 2 updates (measured:
≤ 1.2e-7 on the states, ≤ 5e-6 on the metrics).
"""

import json
import sys
from pathlib import Path

import background
import pytest

TOLERANCE = 1e-5
SCRIPT = Path(__file__).with_name("multidevice_main.py")


@background.job
def multidevice(folder: Path) -> dict:
    """The JSON report of `multidevice_main.py` (4 forced CPU devices)."""
    env = background.package_flags_env("--xla_force_host_platform_device_count=4")
    run = background.run([sys.executable, str(SCRIPT)], 540, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    ("algo", "layout"), [("ppo", "envs4"), ("ppo", "seeds2"), ("hrl4in", "envs4")]
)
def test_a_mesh_trains_the_same_numbers_as_one_device(algo, layout):
    result = multidevice.result()[algo][layout]
    assert result["state"] <= TOLERANCE, result
    assert result["metrics"] <= TOLERANCE, result


@pytest.mark.parametrize("algo", ["ppo", "hrl4in"])
def test_splitting_the_env_batch_moves_no_data_between_devices(algo):
    """Only all-reduces (gradients, advantage statistics, metrics); no all-gather of the
    rollout into a minibatch."""
    assert multidevice.result()[algo]["envs4"]["collectives"] == ["all-reduce"]


def test_a_sharded_run_resumes_bit_for_bit():
    assert multidevice.result()["resume_matches"]


def test_a_batch_that_does_not_split_is_a_one_line_cli_error():
    report = multidevice.result()
    assert report["cli_code"] == 2
    assert report["cli_message"] == (
        "error: num_envs: expected a multiple of devices × ppo.num_minibatches = 4 × 4 = 16 "
        "with mesh_layout=envs, got 8 (or pass fewer --devices)"
    )
