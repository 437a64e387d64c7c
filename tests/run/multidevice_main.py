"""Run by `test_multidevice.py` in a process with 4 forced CPU devices; prints one JSON line.

Trains the same tiny configs on 1 device and on meshes of several (env batch split over 4,
whole seeds over 2), a sharded resume, and a CLI call whose batch does not split.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import re
import sys
import tempfile
from pathlib import Path

import jax
import numpy as np

from hrl4in_jax import train as cli
from hrl4in_jax.config import HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.learners import hrl4in, ppo
from hrl4in_jax.run import runner
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.placement import make_placement
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder

UPDATES = 2  # compared; also the resume check's chunk, so that it reuses the compiled chunk
NET = NetworkConfig(hidden_size=32, gru_size=16)
PPO_CONFIG = TrainConfig(
    network=NET,
    ppo=PPOConfig(num_minibatches=2),
    num_envs=16,
    num_steps=8,
    total_env_steps=16 * 8 * 2 * UPDATES,  # the resume check's run: two chunks
    num_seeds=2,
    chunk_updates=UPDATES,
)
HRL_CONFIG = TrainConfig(
    algo="hrl4in",
    network=NET,
    ppo=PPOConfig(num_minibatches=2),
    hrl=HRLConfig(hl=PPOConfig(num_minibatches=2)),
    num_envs=16,
    num_steps=8,
    total_env_steps=16 * 8 * UPDATES,
    num_seeds=2,
)
QUIET = RunConfig(progress="off", log_tensorboard=False, checkpoint_every=1)


def trained(chunks, config):
    """`(states, metrics, collectives)` after UPDATES updates of `chunks`."""
    states = chunks.init(runner.seed_keys(config.seed, config.num_seeds))
    states, metrics, _ = chunks.run(states, UPDATES)
    hlo = chunks._compiled[UPDATES].as_text()
    collectives = sorted(set(re.findall(r" (all-gather|all-reduce|all-to-all)\(", hlo)))
    return states, metrics, collectives


def largest_difference(a, b) -> float:
    floats = [
        (np.asarray(x, np.float64), np.asarray(y, np.float64))
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
        if np.issubdtype(np.asarray(x).dtype, np.floating)
    ]
    return max(float(np.nanmax(np.abs(x - y))) for x, y in floats)


def compare(chunks_of, config, layouts):
    """Each layout's largest differences from one device, and its collectives."""
    ref_states, ref_metrics, _ = trained(chunks_of(1, "envs"), config)
    out = {}
    for devices, layout in layouts:
        states, metrics, collectives = trained(chunks_of(devices, layout), config)
        out[f"{layout}{devices}"] = {
            "state": largest_difference(ref_states, states),
            "metrics": largest_difference(ref_metrics, metrics),
            "collectives": collectives,
        }
    return out


def chunks_maker(learner):
    """`(devices, layout) -> SeedChunks` of `learner`, each made once (its compiled chunks kept)."""
    return functools.cache(lambda devices, layout: runner.SeedChunks(
        learner, make_placement(devices, layout)))  # fmt: skip


def resume_matches(root: Path, learner, chunks) -> bool:
    """4 updates in one go ≡ 2, checkpoint, restore on the 4-device mesh, 2 more (bit for bit);
    the checkpoint also restores onto one device."""
    whole, split = RunFolder(root / "whole").create(), RunFolder(root / "split").create()
    runner.run_chunked(chunks, PPO_CONFIG, QUIET, whole, "test")
    first = RunConfig(**{**QUIET.__dict__, "stop_after_updates": 2})
    runner.run_chunked(chunks, PPO_CONFIG, first, split, "test")
    runner.run_chunked(chunks, PPO_CONFIG, QUIET, split, "test", resume=True)
    abstract = chunks.abstract_state(runner.seed_keys(PPO_CONFIG.seed, PPO_CONFIG.num_seeds))
    a = Checkpoints(whole.checkpoints_path, keep=3).restore(abstract)[1]
    b = Checkpoints(split.checkpoints_path, keep=3).restore(abstract)[1]
    sharded = a.hidden.sharding.spec == jax.sharding.PartitionSpec(None, "devices")
    one = runner.SeedChunks(learner).abstract_state(runner.seed_keys(PPO_CONFIG.seed, 2))
    c = Checkpoints(whole.checkpoints_path, keep=3).restore(one)[1]  # as evaluation loads it
    same = all(
        np.array_equal(np.asarray(x), np.asarray(y)) and np.array_equal(np.asarray(x), z)
        for x, y, z in zip(jax.tree.leaves(a), jax.tree.leaves(b), jax.tree.leaves(c), strict=True)
    )
    return sharded and c.hidden.sharding.num_devices == 1 and same


def cli_error(root: Path) -> tuple[int, str]:
    """The trainer with 8 envs, 4 minibatches on 4 devices: the exit code and its stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = cli.main(
            ["toy-quick", "--num-envs", "8", "--run-dir", str(root / "bad"), "--progress", "off"]
        )
    return code, err.getvalue().strip()


def main() -> None:
    assert len(jax.devices()) == 4, jax.devices()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        code, message = cli_error(root)
        ppo_learner = ppo.learner(PPO_CONFIG)
        ppo_chunks = chunks_maker(ppo_learner)
        report = {
            "ppo": compare(ppo_chunks, PPO_CONFIG, [(4, "envs"), (2, "seeds")]),
            "hrl4in": compare(chunks_maker(hrl4in.learner(HRL_CONFIG)), HRL_CONFIG, [(4, "envs")]),
            "resume_matches": resume_matches(root, ppo_learner, ppo_chunks(4, "envs")),
            "cli_code": code,
            "cli_message": message,
        }
    print(json.dumps(report))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
