"""Both learners on the door env: the env's HRL defaults, the depth encoder, and (in child
processes, two background jobs) a flat PPO update and the CLI round trip of a tiny `door-hrl4in`
run (its updates, checkpoint and summary) that `python -m hrl4in_jax.evaluate` reads."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import background
import jax
import numpy as np
import pytest

from hrl4in_jax.config import EnvConfig, HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.door import interface
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.env_factory import make_env, make_network
from hrl4in_jax.run.metrics_log import read_records

TINY = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(name="door", door=DoorConfig(max_steps=6, depth_resolution=8)),
    network=NetworkConfig(
        hidden_size=8, gru_size=8, conv_features=(4, 4, 4), conv_strides=(1, 1, 1)
    ),
    ppo=PPOConfig(num_minibatches=2, update_epochs=1),
    hrl=HRLConfig(hl=PPOConfig(num_minibatches=2, update_epochs=1), intrinsic="paper"),
    num_envs=2,
    num_steps=8,
    total_env_steps=2 * 8 * 2,
)


def test_hrl4in_takes_the_door_envs_own_defaults():
    setup = hrl4in.make_setup(TINY)
    assert setup.option_len == 50 and setup.space is interface.SUBGOAL_SPACE
    head = setup.hl_model.head.heads[0]
    np.testing.assert_allclose(head.init_std, np.array([0.6, 0.6, 0.1]) / 4.5, rtol=1e-6)
    np.testing.assert_allclose(head.min_std, np.full(3, 0.05 / 4.5), rtol=1e-6)
    assert len(setup.hl_model.head.heads) == 2  # subgoal and the two-way selector
    no_selector = dataclasses.replace(TINY, hrl=dataclasses.replace(TINY.hrl, use_selector=False))
    assert len(hrl4in.make_setup(no_selector).hl_model.head.heads) == 1


def test_the_original_intrinsic_reward_needs_an_env_potential():
    bad = dataclasses.replace(TINY, hrl=dataclasses.replace(TINY.hrl, intrinsic="original"))
    with pytest.raises(ValueError, match="hrl.intrinsic: env 'door' has no 'original'"):
        hrl4in.make_setup(bad)


@pytest.mark.parametrize("depth", [8, None])
def test_the_depth_encoder_is_there_exactly_with_depth(depth):
    env_config = EnvConfig(name="door", door=DoorConfig(depth_resolution=depth))
    env = make_env(env_config)
    model = make_network(env.action_spec, TINY.network)
    obs = {k: np.zeros((1, *b.shape), b.dtype) for k, b in env.observation_spec.items()}
    hidden = model.initial_hidden(1)
    params = jax.eval_shape(model.init, jax.random.PRNGKey(0), hidden, obs, np.ones(1, bool))
    encoders = {k for k in params["params"] if k.startswith("spatial_encoder")}
    assert encoders == ({"spatial_encoder_depth"} if depth else set())
    if depth:  # 8 → 6 → 4 → 2 pixels of 4 channels into the Dense
        kernel = params["params"]["spatial_encoder_depth"]["dense"]["kernel"]
        assert kernel.shape == (2 * 2 * 4, 8)


def test_a_depth_image_too_small_for_the_convs_is_one_line():
    config = dataclasses.replace(
        TINY, env=EnvConfig(name="door", door=DoorConfig(depth_resolution=6))
    )
    with pytest.raises(ValueError, match=r"network.conv_kernels: the 6×6 observation 'depth'"):
        hrl4in.learner(config)


_PPO_UPDATE = """
import dataclasses, json
import jax, numpy as np
from hrl4in_jax.envs import registry
from hrl4in_jax.learners.api import run_updates
from hrl4in_jax.learners.registry import make_learner
from test_door_learners import TINY

learner = make_learner(dataclasses.replace(TINY, algo="ppo"))
run = registry.jit("door", lambda k: run_updates(learner, learner.init(k), 1))
state, metrics = run(jax.random.PRNGKey(1))
finite = all(np.all(np.isfinite(np.asarray(v))) for v in metrics.values())
print(json.dumps({"finite": bool(finite), "env_steps": int(metrics["env_steps"][-1])}))
"""


def _child_env() -> dict[str, str]:
    here = Path(__file__).parent  # the children import TINY from this module
    return dict(background.package_flags_env(), PYTHONPATH=f"{here}:{here.parent}")


@background.job
def door_ppo_update(folder: Path) -> dict:
    """A flat PPO update on the door env. (That a chunk of updates equals the updates one at a
    time holds whatever the env; the toy tests it.)"""
    checks = background.run([sys.executable, "-c", _PPO_UPDATE], 600, env=_child_env())
    if checks.returncode:
        raise AssertionError(checks.stderr[-3000:])
    return json.loads(checks.stdout.strip().splitlines()[-1])


@background.job
def door_cli_round_trip(folder: Path) -> dict:
    """A tiny `door-hrl4in` CLI run and its evaluation."""
    env = _child_env()
    run_dir = folder / "run"
    train = [sys.executable, "-m", "hrl4in_jax.train", "door-hrl4in", "--num-envs", "4"]
    train += ["--num-steps", "8", "--total-env-steps", "64", "--env.door.max-steps", "20"]
    train += ["--ppo.num-minibatches", "2", "--hrl.hl.num-minibatches", "2"]
    train += ["--network.hidden-size", "16", "--network.gru-size", "16"]
    train += ["--run-dir", str(run_dir), "--progress", "off"]
    trained = background.run(train, 600, env=env)
    out = folder / "eval.json"
    evaluate = [sys.executable, "-m", "hrl4in_jax.evaluate", str(run_dir), "--episodes", "3"]
    evaluated = background.run(evaluate + ["--out", str(out)], 600, env=env)
    return {
        "train": trained,
        "evaluate": evaluated,
        "eval": json.loads(out.read_text()) if out.exists() else None,
        "log": read_records(run_dir / "metrics.jsonl") if trained.returncode == 0 else [],
    }


def test_a_flat_ppo_update_on_the_door_is_finite():
    ppo = door_ppo_update.result()
    assert ppo["finite"] and ppo["env_steps"] == TINY.steps_per_update


def test_a_tiny_door_hrl4in_run_trains_from_the_cli_and_evaluates():
    outcome = door_cli_round_trip.result()
    train, evaluate = outcome["train"], outcome["evaluate"]
    assert train.returncode == 0, train.stderr[-2000:]
    assert "complete: 64 env steps per seed" in train.stdout
    last = outcome["log"][-1]
    assert last["update"] == 2 and {"energy_saving", "env/grasped", "selector/base-only"} <= set(
        last
    )
    assert evaluate.returncode == 0, evaluate.stderr[-2000:]
    (summary,) = outcome["eval"]["summaries"]
    assert outcome["eval"]["env"] == "door" and summary["episodes"] == 3
    for key in ("collision_steps", "time_to/grasped", "time_to/door_open", "time_to/success"):
        assert key in summary
    assert set(summary["selector_usage"]) == {"base-only", "base+arm"}
