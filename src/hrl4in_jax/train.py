"""The trainer CLI: `python -m hrl4in_jax.train [PRESET] [--field value ...]`.

The preset gives every field's default and the flags override them (`--ppo.lr 3e-4`,
`--num-seeds 7`). `--resume RUN_DIR` starts from that run's saved config instead and continues
its trajectory from the latest checkpoint. Bad input exits with code 2 and one line naming the
field (a run folder that cannot be written, a run too large for the device's memory included);
a run stopped by non-finite values exits with code 1, one whose folder stopped taking writes (a
full disk: free space and --resume) with 74 and one line, one stopped by Ctrl-C or SIGTERM
(after saving its last finished chunk) with 130.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import re
import sys
from pathlib import Path
from typing import Annotated, Literal

import jax
import tyro

from hrl4in_jax import xla_flags
from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs import registry
from hrl4in_jax.learners.registry import entry, make_learner
from hrl4in_jax.presets import DEFAULT_PRESET, PRESETS
from hrl4in_jax.run import distributed, runner
from hrl4in_jax.run.checkpoints import CheckpointError
from hrl4in_jax.run.cli_parse import parse_cli
from hrl4in_jax.run.placement import make_placement
from hrl4in_jax.run.restore_echoes import drop_failed_restore_echoes
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder, check_resumable
from hrl4in_jax.run.write_errors import drop_failed_save_echoes

PresetName = Literal[tuple(PRESETS)]  # type: ignore[valid-type]

EXIT_CODES = {"nonfinite": 1, "write_failed": 74, "interrupted": 130}
"""Exit codes of runs that did not finish; 0 for `complete` and `stopped`, 2 for bad input."""


@dataclasses.dataclass(frozen=True)
class Job:
    """Everything one invocation needs: the preset, the train config and the run options."""

    preset: Annotated[
        tyro.conf.Positional[PresetName | None],
        tyro.conf.arg(metavar="[PRESET]"),
    ] = None
    """Named preset (see the list above); default: the resumed run's, else the default preset."""
    train: Annotated[TrainConfig, tyro.conf.arg(name="")] = TrainConfig()
    run: Annotated[RunConfig, tyro.conf.arg(name="")] = RunConfig()


def description() -> str:
    width = max(len(name) for name in PRESETS)
    lines = [f"  {name:<{width}}  {p.description}" for name, p in PRESETS.items()]
    return (
        "Train a learner on a named preset; flags override any field.\n\n"
        f"Presets (default {DEFAULT_PRESET}):\n" + "\n".join(lines)
    )


def parse(args: list[str]) -> tuple[str, TrainConfig, RunConfig]:
    """`(preset, train, run)` from the command line; bad input raises a one-line ValueError.

    Parsed twice: first to learn the preset (or the run to resume), then with that as defaults,
    so `toy-ppo --help` shows toy-ppo's values.
    """
    first = _cli(
        [a for a in args if a not in ("-h", "--help")], Job(train=PRESETS[DEFAULT_PRESET].config)
    )
    if first.preset is not None:
        preset, base_train, base_run = first.preset, PRESETS[first.preset].config, RunConfig()
    elif first.run.resume is not None:
        preset, base_train, base_run = RunFolder(first.run.resume).read_config()
        base_run = dataclasses.replace(base_run, run_dir=None, resume=None)
    else:
        preset, base_train, base_run = DEFAULT_PRESET, PRESETS[DEFAULT_PRESET].config, RunConfig()
    job = _cli(args, Job(preset=first.preset, train=base_train, run=base_run))
    train = job.train.validate()
    runner.check_counters(train)
    return preset, train, job.run.validate()


def _cli(args: list[str], default: Job) -> Job:
    try:
        return parse_cli(
            Job, args, default=default, description=description(), prog="python -m hrl4in_jax.train"
        )
    except ValueError as e:  # tyro would also list None, the "no preset given" value
        bad = re.search(r"invalid choice '(.*)' for argument 'preset'", str(e))
        if bad is None:
            raise
        raise ValueError(
            f"preset: expected one of {', '.join(PRESETS)}, got {bad.group(1)!r}"
        ) from None


def prepare(preset: str, train: TrainConfig, run: RunConfig) -> tuple[RunFolder, bool]:
    """The run folder, and whether it is resumed; checks a resume against the saved config.

    Of several processes only process 0 creates, locks and writes the folder; all of them need
    the same `run_dir` (on a shared file system). A folder that cannot be written is a one-line
    error before anything is created in it.
    """
    primary = distributed.is_primary()
    if run.resume is None:
        if run.run_dir is None and jax.process_count() > 1:
            raise ValueError(
                "run_dir: a multi-process run needs --run-dir, the same on every process"
            )
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        folder = RunFolder(run.run_dir or f"runs/{preset}-{stamp}")
        if primary:
            folder.create()
    else:
        if run.run_dir is not None and Path(run.run_dir) != Path(run.resume):
            raise ValueError("run_dir: a resumed run continues in its own folder; drop --run-dir")
        folder = RunFolder(run.resume, field="resume")
        check_resumable(folder.read_config()[1], train, folder.path)
        if primary:
            folder.lock()
    if primary:
        folder.write_config(preset, train, run)
    distributed.barrier("run folder ready")
    return folder, run.resume is not None


def main(argv: list[str] | None = None) -> int:
    """Runs the CLI; returns the exit code (see `EXIT_CODES`)."""
    xla_flags.apply()  # before anything starts a jax backend
    try:
        preset, train, run = parse(sys.argv[1:] if argv is None else argv)
        distributed.initialize(run.distributed)  # before anything touches a device
        placement = make_placement(run.devices, run.mesh_layout)
        placement.check(train)
        learner = make_learner(train)
        folder, resume = prepare(preset, train, run)
        params_of = entry(train.algo).policy_params
        options = registry.compiler_options(train.env.name)
        chunks = runner.SeedChunks(learner, placement, params_of, options)
        summary = runner.run_chunked(chunks, train, run, folder, preset, resume)
    except (ValueError, CheckpointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if distributed.is_primary():
        print(json.dumps(summary))
        if summary["status"] == "write_failed":
            print(f"error: {summary['message']}", file=sys.stderr)
        else:
            print(report(summary))
    return EXIT_CODES.get(summary["status"], 0)


def report(summary: dict) -> str:
    """The closing line: status, env steps, success rate (mean and per seed)."""
    seeds = summary["success"] or []
    per_seed = ", ".join("-" if s is None else f"{s:.2f}" for s in seeds)
    mean = summary["success_mean"]
    mean_text = "-" if mean is None else f"{mean:.3f}"
    text = (
        f"{summary['status']}: {summary['env_steps_per_seed']:,} env steps per seed, "
        f"success rate {mean_text} (per seed: {per_seed}); run folder {summary['run_dir']}"
    )
    text += f"\n{summary['message']}" if summary["message"] else ""
    divergence = summary.get("divergence")
    return text + (f"\nwarning: {divergence['message']}" if divergence else "")


if __name__ == "__main__":
    drop_failed_restore_echoes()
    drop_failed_save_echoes()
    sys.exit(main())
