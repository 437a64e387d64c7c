"""Drives a learner in compiled chunks of updates over all seeds, with I/O between chunks.

One program `jax.jit(jax.vmap(chunk))` runs K updates for N seeds and is compiled once (plus once
for a shorter final chunk when K does not divide the run). Between chunks the host reduces the
metrics, logs them, checks that everything is finite and saves checkpoints. A chunk with a
non-finite metric or train-state leaf is dropped: the run stops and its checkpoints stay as they
were.
"""

from __future__ import annotations

import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.learners.api import Learner, run_updates
from hrl4in_jax.run import distributed
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.metrics_log import (
    MetricsLog,
    NullLog,
    is_episode_metric,
    last_record,
    reduce_chunk,
    seed_mean,
)
from hrl4in_jax.run.placement import Placement, make_placement
from hrl4in_jax.run.progress import ProgressDisplay
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder
from hrl4in_jax.run.stop_signal import StopOnSignal

MAX_INT32 = 2**31 - 1
MAX_SEED = 2**32 - 1


def check_counters(config: TrainConfig) -> None:
    """A one-line ValueError for counts that the learners' int32 counters (the update count) or
    the 32-bit PRNG seed cannot hold, before any folder exists; jax would raise an
    OverflowError mid-run, or a larger seed would silently repeat a smaller one."""
    spu = config.steps_per_update
    if config.num_updates > MAX_INT32:
        raise ValueError(
            f"total_env_steps: expected at most {MAX_INT32 * spu + spu - 1} ({MAX_INT32} updates "
            f"of num_envs × num_steps = {spu}, the learners' int32 update count), "
            f"got {config.total_env_steps}"
        )
    if not 0 <= config.seed <= MAX_SEED:
        raise ValueError(f"seed: expected an integer in 0 … {MAX_SEED}, got {config.seed}")


def seed_keys(seed: int, num_seeds: int) -> jax.Array:
    """`[N, 2]` uint32 keys; run i's key is fold_in(PRNGKey(seed), i), whatever N is."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(num_seeds))


def finite_per_seed(train_state: Any) -> jax.Array:
    """`[N]` bool: every float leaf of each seed's train state is finite."""
    leaves = [x for x in jax.tree.leaves(train_state) if jnp.issubdtype(x.dtype, jnp.inexact)]
    flags = [jnp.isfinite(x).all(axis=tuple(range(1, x.ndim))) for x in leaves]
    return jnp.stack(flags).all(axis=0) if flags else jnp.ones((), bool)


class SeedChunks:
    """The learner over seeds: `init(keys)` (seed by seed) and `run(states, k)` (vmapped), each
    compiled once.

    The states live on `placement`'s mesh (default: the first device alone); metrics and the
    finite flags come back replicated, so every process can read them.
    """

    def __init__(self, learner: Learner, placement: Placement | None = None):
        self._learner = learner
        self.placement = placement or make_placement(1)
        # Seeds one after another (same values as vmap): under vmap the orthogonal inits become
        # batched LAPACK QRs, and jaxlib 0.10's CPU runtime deadlocks when two of them split
        # their batch over an intra-op pool that they both occupy (2 cores, 4+ seeds, Dense 256).
        self._init = lambda keys: jax.lax.map(learner.init, keys)
        self._compiled: dict[int, Any] = {}
        self.compile_s = 0.0

    @property
    def compiled_lengths(self) -> list[int]:
        """Chunk lengths compiled so far (one, plus a shorter final chunk if K does not divide)."""
        return sorted(self._compiled)

    def shardings(self, keys: jax.Array) -> Any:
        """The sharding of every leaf of the seed-stacked train state."""
        return self._shardings_of(jax.eval_shape(self._init, keys))

    def _shardings_of(self, abstract: Any) -> Any:
        return self.placement.state_shardings(abstract, self._learner.env_batched(abstract))

    def init(self, keys: jax.Array) -> Any:
        """Fresh states, laid out on the mesh as restored checkpoints are, so that a fresh and a
        resumed run lower to the same program (and share a compilation cache)."""
        keys = jax.device_put(np.asarray(keys), self.placement.replicated)
        return jax.jit(self._init, out_shardings=self.shardings(keys))(keys)

    def abstract_state(self, keys: jax.Array) -> Any:
        """Shapes, dtypes and shardings of `init(keys)` without running it (for restoring)."""
        abstract = jax.eval_shape(self._init, keys)
        return jax.tree.map(
            lambda a, s: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=s),
            abstract,
            self._shardings_of(abstract),
        )

    def run(self, states: Any, num_updates: int) -> tuple[Any, dict[str, np.ndarray], np.ndarray]:
        """`(states, metrics [N, K] on the host, finite [N])` after `num_updates` updates."""
        try:
            if num_updates not in self._compiled:
                start = time.perf_counter()
                chunk = lambda s: _chunk(self._learner, s, num_updates)
                shardings = jax.tree.map(lambda x: x.sharding, states)
                out = (shardings, self.placement.replicated, self.placement.replicated)
                compiled = jax.jit(chunk, in_shardings=(shardings,), out_shardings=out)
                self._compiled[num_updates] = compiled.lower(states).compile()
                self.compile_s += time.perf_counter() - start
            states, metrics, finite = self._compiled[num_updates](states)
        except jax.errors.JaxRuntimeError as e:
            if "RESOURCE_EXHAUSTED" not in str(e):
                raise
            raise ValueError(_out_of_memory_message(e)) from e
        return states, jax.device_get(metrics), np.asarray(finite)


def _out_of_memory_message(error: Exception) -> str:
    """One line for a chunk that does not fit in device memory: what XLA said, and what to lower."""
    said = next((line for line in str(error).splitlines() if "memory" in line.lower()), "")
    said = said.split(" [", 1)[0].removeprefix("RESOURCE_EXHAUSTED: ").strip().rstrip(".")
    return (
        f"num_envs: one chunk of updates does not fit in device memory ({said}); lower num_envs, "
        f"num_steps or num_seeds, or raise the num_minibatches of each level"
    )


def _chunk(learner: Learner, states: Any, num_updates: int):
    states, metrics = jax.vmap(lambda s: run_updates(learner, s, num_updates))(states)
    return states, metrics, finite_per_seed(states)


def nonfinite_metrics(raw: dict[str, np.ndarray]) -> list[str]:
    """Non-episode metrics with a non-finite value, and `nonfinite` where the learner raised it.

    Episode statistics may be NaN for an update that finished no episode; nothing else may.
    """
    bad = [
        name
        for name, values in raw.items()
        if not is_episode_metric(name) and not np.isfinite(values).all()
    ]
    if "nonfinite" in raw and np.any(np.asarray(raw["nonfinite"]) > 0):
        bad.append("nonfinite")
    return sorted(set(bad))


def train(
    chunks: SeedChunks,
    config: TrainConfig,
    run: RunConfig,
    folder: RunFolder,
    preset: str,
    resume: bool = False,
) -> dict[str, Any]:
    """Trains (or, with `resume`, continues from the latest checkpoint) and returns the summary.

    `chunks` is the learner of `config` vmapped over seeds (`SeedChunks(make_train(config))`);
    its compiled chunks are reused by later calls with the same shapes.

    A resumed run without a committed checkpoint (it died in its first chunks) starts at
    update 0 in its folder, dropping the log lines and events of that attempt.

    The summary's `status` is `complete`, `stopped` (by `run.stop_after_updates`), `interrupted`
    (Ctrl-C or SIGTERM; the last finished chunk is saved) or `nonfinite` (nothing of that chunk
    is saved). `wall_s` is this invocation's wall-clock; `run_wall_s` (also on every log line)
    adds that of the earlier invocations, up to the checkpoint this one resumed from.
    """
    check_counters(config)
    keys = seed_keys(config.seed, config.num_seeds)
    primary = distributed.is_primary()
    checkpoints = Checkpoints(folder.checkpoints_path, run.keep_checkpoints)
    done = 0
    latest = checkpoints.latest_step() if resume else None
    if latest is not None and latest >= config.num_updates:
        raise ValueError(
            f"total_env_steps: the run already did {latest} of {config.num_updates} updates; "
            f"raise it to continue"
        )
    if latest is not None:
        done, states = checkpoints.restore(chunks.abstract_state(keys))
    else:  # a new run, or one resumed before its first checkpoint: from update 0
        states = chunks.init(keys)
    spu, n = config.steps_per_update, config.num_seeds
    stop_at = config.num_updates
    if run.stop_after_updates is not None:
        stop_at = min(stop_at, done + run.stop_after_updates)
    resumed_at = done if resume else None
    resumed_env_steps = None if resumed_at is None else done * spu
    log = (
        MetricsLog(folder.path, run.log_tensorboard, resumed_at, resumed_env_steps)
        if primary
        else NullLog()
    )
    last = last_record(folder.metrics_path, done)
    earlier_s = _earlier_wall_s(last) if resume else 0.0
    saved = resumed_at
    status, message = "complete", ""
    start, run_s, chunk_index = time.perf_counter(), 0.0, 0
    mode = run.progress if primary else "off"
    display = ProgressDisplay(mode, config.num_updates * spu, done * spu, n)
    stop, caught = StopOnSignal(), False
    try:
        try:
            with display, stop:
                while done < stop_at and not stop.requested:
                    k = min(config.chunk_updates, stop_at - done)
                    compile_before, chunk_start = chunks.compile_s, time.perf_counter()
                    new_states, raw, finite = chunks.run(states, k)
                    chunk_s = time.perf_counter() - chunk_start
                    chunk_s -= chunks.compile_s - compile_before
                    bad = nonfinite_metrics(raw)
                    if bad or not finite.all():
                        status = "nonfinite"
                        message = _nonfinite_message(done, k, bad, finite, saved, folder)
                        break
                    states, done, chunk_index = new_states, done + k, chunk_index + 1
                    run_s += chunk_s
                    wall_s = time.perf_counter() - start
                    last = {
                        "update": done,
                        "env_steps": done * spu,
                        "wall_s": round(wall_s, 3),
                        "run_wall_s": round(earlier_s + wall_s, 3),
                        "chunk_s": round(chunk_s, 4),
                        "steps_per_s": round(k * spu * n / chunk_s, 1),
                    }
                    last.update((m, v) for m, v in reduce_chunk(raw).items() if m not in last)
                    log.write(last)
                    ret, success = _scores(last)
                    average_rate = (done - (resumed_at or 0)) * spu * n / run_s
                    display.update(done * spu, average_rate, ret, success)
                    if chunk_index % run.checkpoint_every == 0 or done == stop_at:
                        checkpoints.save(done, states, success, ret)
                        saved = done
        except KeyboardInterrupt:  # a second Ctrl-C, mid-chunk: the last finished chunk is whole
            caught = True
        if (caught or stop.requested) and status != "nonfinite":
            status, message = "interrupted", f"interrupted after update {done}; --resume continues"
            if done != saved:
                ret, success = _scores(last)
                checkpoints.save(done, states, success, ret)
    finally:
        checkpoints.wait()
        log.close()
    if status == "complete" and done < config.num_updates:
        status = "stopped"
        message = f"stopped after update {done} of {config.num_updates}; --resume to continue"
    last, trained = last or {}, done - (resumed_at or 0)
    wall_s = time.perf_counter() - start
    summary = {
        "status": status,
        "message": message,
        "preset": preset,
        "run_dir": str(folder.path),
        "updates": done,
        "num_updates": config.num_updates,
        "env_steps_per_seed": done * spu,
        "num_seeds": n,
        "wall_s": round(wall_s, 3),
        "run_wall_s": round(earlier_s + wall_s, 3),
        "compile_s": round(chunks.compile_s, 3),
        "steps_per_s": round(trained * spu * n / run_s, 1) if run_s > 0 else None,
        "success": last.get("success"),
        "success_mean": _json_float(_scores(last)[1]),
        "episode_return": last.get("episode_return"),
        "episode_length": last.get("episode_length"),
        "latest_checkpoint": checkpoints.latest_step(),
        "best_checkpoint": checkpoints.best_step(),
    }
    checkpoints.close()
    if primary:
        folder.write_summary(summary)
    return summary


def _earlier_wall_s(record: dict[str, Any] | None) -> float:
    """Wall-clock of the invocations before a resume, up to its checkpoint's log line."""
    record = record or {}
    return float(record.get("run_wall_s", record.get("wall_s", 0.0)))


def _scores(record: dict[str, Any] | None) -> tuple[float, float]:
    """`(mean return, mean success)` over seeds of a chunk record; NaN where there is none."""
    record = record or {}
    return seed_mean(record.get("episode_return", [])), seed_mean(record.get("success", []))


def _nonfinite_message(
    done: int, k: int, bad: list[str], finite: np.ndarray, saved: int | None, folder: RunFolder
) -> str:
    what = list(bad)
    if not finite.all():
        seeds = ", ".join(str(i) for i in np.flatnonzero(~finite))
        what.append(f"train state of seed {seeds}")
    kept = (
        f"the last good checkpoint is update {saved} in {folder.checkpoints_path}"
        if saved is not None
        else "no checkpoint had been saved yet"
    )
    return (
        f"non-finite values in updates {done + 1}–{done + k} ({', '.join(what)}); "
        f"stopped without saving them; {kept}"
    )


def _json_float(x: float) -> float | None:
    return None if x != x else x
