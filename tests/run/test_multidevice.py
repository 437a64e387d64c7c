"""Training on a mesh of 4 CPU devices equals 1 device up to float reduction order.

Runs `multidevice_main.py` in a subprocess with `--xla_force_host_platform_device_count=4`
(the device count is fixed when jax starts), started by `conftest.py` as soon as these tests are
collected. Tolerance: 1e-5 absolute on every train-state
leaf and metric after 3 updates (measured: ≤ 1.2e-7 on the states, ≤ 5e-6 on the metrics).
"""

import pytest

TOLERANCE = 1e-5


@pytest.fixture
def report(multidevice_report):
    return multidevice_report


@pytest.mark.parametrize(
    ("algo", "layout"), [("ppo", "envs4"), ("ppo", "seeds2"), ("hrl4in", "envs4")]
)
def test_a_mesh_trains_the_same_numbers_as_one_device(report, algo, layout):
    result = report[algo][layout]
    assert result["state"] <= TOLERANCE, result
    assert result["metrics"] <= TOLERANCE, result


@pytest.mark.parametrize("algo", ["ppo", "hrl4in"])
def test_splitting_the_env_batch_moves_no_data_between_devices(report, algo):
    """Only all-reduces (gradients, advantage statistics, metrics); no all-gather of the
    rollout into a minibatch."""
    assert report[algo]["envs4"]["collectives"] == ["all-reduce"]


def test_a_sharded_run_resumes_bit_for_bit(report):
    assert report["resume_matches"]


def test_a_batch_that_does_not_split_is_a_one_line_cli_error(report):
    assert report["cli_code"] == 2
    assert report["cli_message"] == (
        "error: num_envs: expected a multiple of devices × ppo.num_minibatches = 4 × 4 = 16 "
        "with mesh_layout=envs, got 8 (or pass fewer --devices)"
    )
