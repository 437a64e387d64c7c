"""Run-to-run determinism: a hash of the train state after K updates of a preset, twice in one
process, with the time of each run (the first includes compilation).

Both runs use one compiled program, so they should match; run the script in two processes
(each compiles afresh) and compare the hashes across them, which is what a resumed run relies
on. The package sets XLA's deterministic GPU ops (`hrl4in_jax.xla_flags`); to see a GPU without
them, run with `XLA_FLAGS=--xla_gpu_deterministic_ops=false`. One JSON line per preset.

    python benchmarks/determinism.py --presets toy-ppo toy-hrl4in
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import time

import jax
import numpy as np

from hrl4in_jax import xla_flags
from hrl4in_jax.learners.registry import make_learner
from hrl4in_jax.presets import PRESETS
from hrl4in_jax.run.runner import SeedChunks


def digest(tree) -> str:
    """The first 16 hex digits of a SHA-256 over every leaf's bytes."""
    h = hashlib.sha256()
    for x in jax.tree.leaves(jax.device_get(tree)):
        h.update(np.ascontiguousarray(x).tobytes())
    return h.hexdigest()[:16]


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--presets", nargs="+", default=["toy-ppo", "toy-hrl4in"], choices=sorted(PRESETS)
    )
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args()
    for name in args.presets:
        config = dataclasses.replace(PRESETS[name].config, num_seeds=args.seeds)
        chunks = SeedChunks(make_learner(config))
        keys = jax.random.split(jax.random.PRNGKey(config.seed), args.seeds)
        runs = []
        for _ in range(2):
            start = time.perf_counter()
            states, metrics, _ = chunks.run(chunks.init(keys), args.updates)
            jax.block_until_ready(states)
            seconds = round(time.perf_counter() - start, 2)
            runs.append({"state": digest(states), "metrics": digest(metrics), "s": seconds})
        line = {
            "device": jax.devices()[0].device_kind,
            "jax_version": jax.__version__,
            "xla_flags": os.environ.get("XLA_FLAGS", ""),
            "preset": name,
            "seeds": args.seeds,
            "updates": args.updates,
            "compile_s": round(chunks.compile_s, 1),
            "runs": runs,
        }
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
