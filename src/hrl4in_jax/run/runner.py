"""Drives a learner in compiled chunks of updates over all seeds, with I/O between chunks.

One program `jax.jit(jax.vmap(chunk))` runs K updates for N seeds and is compiled once (plus once
for a shorter final chunk when K does not divide the run). Between chunks the host reduces the
metrics, logs them, checks that everything is finite and saves checkpoints. A chunk with a
non-finite metric or train-state leaf is dropped: the run stops and its checkpoints stay as they
were. Losses or parameters past sane bounds (`divergence`) are a warning; a failed write of the
run folder (a full disk) stops the run with one line (`write_errors`), keeping what is committed.
"""

from __future__ import annotations

import contextlib
import gc
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.run import distributed
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.divergence import divergence_message, divergence_signs
from hrl4in_jax.run.metrics_log import (
    MetricsLog,
    NullLog,
    is_episode_metric,
    records_upto,
    reduce_chunk,
    seed_mean,
)
from hrl4in_jax.run.progress import ProgressDisplay
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder
from hrl4in_jax.run.seed_chunks import SeedChunks, check_counters, seed_keys

__all__ = ["SeedChunks", "check_counters", "nonfinite_metrics", "run_chunked", "seed_keys"]
from hrl4in_jax.run.stop_signal import StopOnSignal
from hrl4in_jax.run.write_errors import WriteError, checkpoint_what, quiet_failed_saves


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


def run_chunked(
    chunks: SeedChunks,
    config: TrainConfig,
    run: RunConfig,
    folder: RunFolder,
    preset: str,
    resume: bool = False,
) -> dict[str, Any]:
    """Trains (or, with `resume`, continues from the latest checkpoint) and returns the summary.

    `chunks` is the learner of `config` vmapped over seeds (`SeedChunks(make_learner(config))`);
    its compiled chunks are reused by later calls with the same shapes.

    A resumed run without a committed checkpoint (it died in its first chunks) starts at
    update 0 in its folder, dropping the log lines and events of that attempt; one whose last
    checkpoint is its final update (killed before its summary) only rewrites the summary.

    The summary's `status` is `complete`, `stopped` (by `run.stop_after_updates`), `interrupted`
    (Ctrl-C or SIGTERM; the last finished chunk is saved), `nonfinite` (nothing of that chunk
    is saved) or `write_failed` (a write of the run folder failed, e.g. a full disk; what was
    committed stays). `divergence` names the first chunk whose losses or parameters passed
    the bounds of `divergence`, else None. `wall_s` is this invocation's wall-clock;
    `run_wall_s` (also on every log line) adds that of the earlier invocations, up to the
    checkpoint this one resumed from.
    """
    check_counters(config)
    keys = seed_keys(config.seed, config.num_seeds)
    primary = distributed.is_primary()
    checkpoints = Checkpoints(folder.checkpoints_path, run.keep_checkpoints)
    done = 0
    latest = checkpoints.latest_step() if resume else None
    if latest is not None and latest > config.num_updates:
        raise ValueError(
            f"total_env_steps: the run already did {latest} updates, more than the "
            f"{config.num_updates} of this budget; raise it to continue"
        )
    if latest is not None and latest == config.num_updates:
        return _finished_summary(checkpoints, config, folder, preset, latest)
    if latest is not None:
        done, states = checkpoints.restore(chunks.abstract_state(keys))
    else:  # a new run, or one resumed before its first checkpoint: from update 0
        states = chunks.init(keys)
    spu, n = config.steps_per_update, config.num_seeds
    stop_at = config.num_updates
    if run.stop_after_updates is not None:
        stop_at = min(stop_at, done + run.stop_after_updates)
    resumed_at = done if resume else None
    earlier = records_upto(folder.metrics_path, done) if resume else []
    earlier_s = _earlier_wall_s(earlier[-1] if earlier else None)
    saved = resumed_at
    status, message, failure = "complete", "", None
    divergence = first_divergence(earlier)
    start, run_s, chunk_index = time.perf_counter(), 0.0, 0
    mode = run.progress if primary else "off"
    display = ProgressDisplay(mode, config.num_updates * spu, done * spu, n)
    stop, caught, log, last = StopOnSignal(), False, NullLog(), earlier[-1] if earlier else None
    with quiet_failed_saves():
        try:
            try:
                if primary:
                    resumed_steps = None if resumed_at is None else done * spu
                    log = _written(
                        folder.metrics_path,
                        MetricsLog,
                        folder.path,
                        run.log_tensorboard,
                        resumed_at,
                        resumed_steps,
                    )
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
                        _written(folder.metrics_path, log.write, last)
                        if divergence is None and (divergence := first_divergence([last])):
                            _warn(divergence["message"], primary)
                        ret, success, episodes = _scores(last)
                        average_rate = (done - (resumed_at or 0)) * spu * n / run_s
                        display.update(done * spu, average_rate, ret, success, episodes)
                        if chunk_index % run.checkpoint_every == 0 or done == stop_at:
                            _save(checkpoints, done, states, last, saved)
                            saved = done
            except KeyboardInterrupt:  # a second Ctrl-C mid-chunk: the last finished one is whole
                caught = True
            if (caught or stop.requested) and status != "nonfinite":
                status = "interrupted"
                message = f"interrupted after update {done}; --resume continues"
                if done != saved:
                    _save(checkpoints, done, states, last, saved)
                    saved = done
        except WriteError as e:
            failure = e
        finally:
            failure = _finish_writes(checkpoints, log, folder, saved, failure)
            if failure is not None:  # orbax's failed-save tasks go now, their reports filtered,
                gc.collect()  # not later in the middle of whatever runs (e.g. an ast.parse)
    committed = folder.checkpoint_steps()
    if failure is not None:
        status, message = "write_failed", failure.message(_last(committed), folder.path)
    elif status == "complete" and done < config.num_updates:
        status = "stopped"
        message = f"stopped after update {done} of {config.num_updates}; --resume to continue"
    trained, wall_s = done - (resumed_at or 0), time.perf_counter() - start
    best = checkpoints.best_step()
    summary = {
        **_summary_head(status, message, preset, folder, config, done),
        "wall_s": round(wall_s, 3),
        "run_wall_s": round(earlier_s + wall_s, 3),
        "compile_s": round(chunks.compile_s, 3),
        "steps_per_s": round(trained * spu * n / run_s, 1) if run_s > 0 else None,
        **_summary_scores(last),
        "latest_checkpoint": _last(committed),
        "best_checkpoint": best if best in committed else None,
        "divergence": divergence,
    }
    _close(checkpoints)
    return _write_summary(folder, summary, primary)


def first_divergence(records: list[dict[str, Any]]) -> dict[str, Any] | None:
    """`{"update", "message"}` of the first log record past the divergence bounds, else None."""
    for record in records:
        signs = divergence_signs(record)
        if signs:
            return {
                "update": record["update"],
                "message": divergence_message(record["update"], signs),
            }
    return None


def _written(path: Any, write: Callable, *args: Any) -> Any:
    """`write(*args)`; an OSError becomes a `WriteError` naming its file (else `path`)."""
    try:
        return write(*args)
    except OSError as e:
        raise WriteError(str(e.filename or path), e) from e


def _save(
    checkpoints: Checkpoints, step: int, states: Any, record: dict | None, pending: int | None
) -> None:
    """Starts saving `step`; orbax raises here what failed in the save still `pending`."""
    ret, success, episodes = _scores(record)
    try:
        checkpoints.save(step, states, success, ret, episodes)
    except Exception as e:  # orbax and tensorstore raise many types for a failed write
        raise WriteError(checkpoint_what(e, checkpoints.directory, pending or step), e) from e


def _finish_writes(
    checkpoints: Checkpoints,
    log: MetricsLog | NullLog,
    folder: RunFolder,
    pending: int | None,
    failure: WriteError | None,
) -> WriteError | None:
    """Waits for the saves in flight and closes the log; the first failed write, if any (an
    exception already on its way out is left to go on)."""
    try:
        checkpoints.wait()
    except Exception as e:  # orbax re-raises the failure of its save threads here
        failure = failure or WriteError(checkpoint_what(e, checkpoints.directory, pending), e)
    try:
        log.close()
    except OSError as e:
        failure = failure or WriteError(str(folder.metrics_path), e)
    return failure


def _close(checkpoints: Checkpoints) -> None:
    """Closes orbax's manager; after a failed save it raises that again (reported already)."""
    with contextlib.suppress(Exception):
        checkpoints.close()


def _warn(message: str, primary: bool) -> None:
    if primary:
        print(f"warning: {message}", file=sys.stderr, flush=True)


def _write_summary(folder: RunFolder, summary: dict[str, Any], primary: bool) -> dict[str, Any]:
    """Writes `summary.json` (process 0); when that write alone fails, the summary returned
    says so (the CLI prints it)."""
    if not primary:
        return summary
    try:
        folder.write_summary(summary)
    except OSError as e:
        if summary["status"] != "write_failed":
            failure = WriteError(str(folder.summary_path), e)
            summary["status"] = "write_failed"
            summary["message"] = failure.message(summary["latest_checkpoint"], folder.path)
    return summary


def _finished_summary(
    checkpoints: Checkpoints, config: TrainConfig, folder: RunFolder, preset: str, step: int
) -> dict[str, Any]:
    """The summary of a run resumed after its final checkpoint (killed before it wrote its
    summary): rewritten from the log record of that update, nothing trained."""
    records = records_upto(folder.metrics_path, step)
    last = records[-1] if records else None
    message = f"the run had done all {step} updates; its summary is rewritten"
    summary = {
        **_summary_head("complete", message, preset, folder, config, step),
        "wall_s": 0.0,
        "run_wall_s": _earlier_wall_s(last),
        "compile_s": 0.0,
        "steps_per_s": None,
        **_summary_scores(last),
        "latest_checkpoint": step,
        "best_checkpoint": checkpoints.best_step(),
        "divergence": first_divergence(records),
    }
    _close(checkpoints)
    return _write_summary(folder, summary, distributed.is_primary())


def _summary_head(
    status: str, message: str, preset: str, folder: RunFolder, config: TrainConfig, done: int
) -> dict[str, Any]:
    return {
        "status": status,
        "message": message,
        "preset": preset,
        "run_dir": str(folder.path),
        "updates": done,
        "num_updates": config.num_updates,
        "env_steps_per_seed": done * config.steps_per_update,
        "num_seeds": config.num_seeds,
    }


def _summary_scores(last: dict[str, Any] | None) -> dict[str, Any]:
    last = last or {}
    return {
        "success": last.get("success"),
        "success_mean": _json_float(_scores(last)[1]),
        "episode_return": last.get("episode_return"),
        "episode_length": last.get("episode_length"),
    }


def _last(steps: list[int]) -> int | None:
    return steps[-1] if steps else None


def _earlier_wall_s(record: dict[str, Any] | None) -> float:
    """Wall-clock of the invocations before a resume, up to its checkpoint's log line."""
    record = record or {}
    return float(record.get("run_wall_s", record.get("wall_s", 0.0)))


def _scores(record: dict[str, Any] | None) -> tuple[float, float, float]:
    """`(mean return, mean success, episodes)` of a chunk record: means over seeds (NaN where
    there is none) and the episodes that ended in the chunk, summed over seeds."""
    record = record or {}
    episodes = float(np.nansum(np.asarray(record.get("episodes", []), float)))
    return (
        seed_mean(record.get("episode_return", [])),
        seed_mean(record.get("success", [])),
        episodes,
    )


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
