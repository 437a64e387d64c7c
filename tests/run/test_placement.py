"""The device mesh and layouts on one device: shardings per leaf, and every bad input's message.

Several devices are tested in `test_multidevice.py` (a subprocess with forced CPU devices).
"""

import dataclasses

import jax
import pytest
from jax.sharding import PartitionSpec

from hrl4in_jax.config import HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.learners import ppo
from hrl4in_jax.run import distributed
from hrl4in_jax.run.placement import AXIS, check_split, make_placement
from hrl4in_jax.run.run_config import DistributedConfig, RunConfig
from hrl4in_jax.run.runner import SeedChunks, seed_keys

CONFIG = TrainConfig(
    network=NetworkConfig(hidden_size=8, gru_size=8),
    ppo=PPOConfig(num_minibatches=2),
    num_envs=8,
    num_steps=4,
    total_env_steps=64,
    num_seeds=2,
)


def _specs(tree):
    """The PartitionSpec leaves of a tree of shardings."""
    specs = jax.tree.map(lambda s: s.spec, tree)
    return jax.tree.leaves(specs, is_leaf=lambda x: isinstance(x, PartitionSpec))


def test_the_env_batch_is_split_and_everything_else_replicated():
    chunks = SeedChunks(ppo.learner(CONFIG), make_placement(1, "envs"))
    shardings = chunks.shardings(seed_keys(0, 2))
    split = PartitionSpec(None, AXIS)
    batched = _specs((shardings.env_state, shardings.hidden, shardings.episode_start))
    assert len(batched) > 2 and all(s == split for s in batched)
    others = _specs((shardings.params, shardings.opt_state, shardings.key, shardings.update))
    assert others and all(s == PartitionSpec() for s in others)


def test_the_seeds_layout_splits_every_leaf_by_seed():
    chunks = SeedChunks(ppo.learner(CONFIG), make_placement(1, "seeds"))
    specs = _specs(chunks.shardings(seed_keys(0, 2)))
    assert specs and all(s == PartitionSpec(AXIS) for s in specs)


def test_more_devices_than_visible_is_an_error_naming_the_field():
    with pytest.raises(ValueError, match=r"^devices: expected at most the 1 visible CPU devices"):
        make_placement(2)
    assert make_placement(0).num_devices == 1


@pytest.mark.parametrize(
    ("config", "devices", "layout", "message"),
    [
        (CONFIG, 3, "envs", r"^num_envs: expected a multiple of devices × ppo.num_minibatches"),
        (
            dataclasses.replace(
                CONFIG, algo="hrl4in", hrl=HRLConfig(hl=PPOConfig(num_minibatches=8))
            ),
            2,
            "envs",
            r"^num_envs: .* hrl.hl.num_minibatches = 2 × 8 = 16 with mesh_layout=envs, got 8 \(or",
        ),
        (CONFIG, 4, "seeds", r"^num_seeds: expected a multiple of the 4 devices"),
    ],
)
def test_a_batch_that_does_not_split_over_the_devices_is_an_error(config, devices, layout, message):
    with pytest.raises(ValueError, match=message):
        check_split(config, devices, layout)


def test_batches_that_split_pass():
    check_split(CONFIG, 4, "envs")  # 8 envs = 4 devices × 2 minibatches
    check_split(CONFIG, 2, "seeds")


@pytest.mark.parametrize(
    ("run", "message"),
    [
        (RunConfig(devices=-1), r"^devices: expected 0 \(every device\) or a positive integer"),
        (RunConfig(mesh_layout="rows"), r"^mesh_layout: expected one of envs, seeds, got 'rows'"),
        (
            RunConfig(distributed=DistributedConfig(num_processes=2, process_id=2)),
            r"^distributed.process_id: expected an integer in 0 … 1, got 2",
        ),
        (
            RunConfig(distributed=DistributedConfig(timeout_s=0)),
            r"^distributed.timeout_s: expected a positive integer",
        ),
    ],
)
def test_invalid_run_options_name_the_field(run, message):
    with pytest.raises(ValueError, match=message):
        run.validate()


def test_a_single_process_needs_no_distributed_setup(monkeypatch):
    for name in ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID"):
        monkeypatch.delenv(name, raising=False)
    assert distributed.initialize(DistributedConfig()) is False
    assert distributed.is_primary()


def test_incomplete_distributed_fields_name_the_missing_one(monkeypatch):
    for name in ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID"):
        monkeypatch.delenv(name, raising=False)
    config = DistributedConfig(coordinator_address="localhost:1234", num_processes=2)
    with pytest.raises(ValueError, match=r"^distributed.process_id: expected a value"):
        distributed.initialize(config)
    monkeypatch.setenv("JAX_PROCESS_ID", "one")
    with pytest.raises(ValueError, match=r"^JAX_PROCESS_ID: expected an integer, got 'one'"):
        distributed.initialize(config)
