"""Restores a trained policy from a run folder without changing anything in it.

The run folder's `config.yaml` rebuilds the learner; its abstract train state (all seeds) gives
orbax the shapes to restore into. Every failure is a one-line `RunFolderError` naming what is
wrong: a missing folder, a missing or unreadable config, no checkpoint yet, an unknown checkpoint
choice, or a checkpoint that does not fit the config.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from pathlib import Path
from typing import Any

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.learners.registry import make_learner
from hrl4in_jax.run.checkpoints import CheckpointError, Checkpoints
from hrl4in_jax.run.run_folder import RunFolder
from hrl4in_jax.run.seed_chunks import SeedChunks, seed_keys

CHECKPOINT_CHOICES = ("latest", "best")


class RunFolderError(ValueError):
    """A run folder cannot be evaluated; the message is one line naming why."""


@dataclasses.dataclass(frozen=True)
class LoadedRun:
    """A restored run: its config and the seed-vmapped train state (leaves `[num_seeds, ...]`)."""

    path: Path
    preset: str
    config: TrainConfig
    train_state: Any
    step: int  # the update the checkpoint was saved at


@contextlib.contextmanager
def _quiet_orbax():
    """Hides orbax's warnings that a read-only manager will not save (the point here)."""
    logger = logging.getLogger("absl")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def load_run(run_dir: str | Path, checkpoint: str | int = "latest") -> LoadedRun:
    """The run's config and its `latest`, `best` (`run.checkpoints.score_of`) or given-update
    checkpoint, restored read-only."""
    folder = RunFolder(run_dir)
    if not folder.path.is_dir():
        raise RunFolderError(f"run_dir: {folder.path} does not exist or is not a folder")
    if not folder.config_path.is_file():
        raise RunFolderError(f"run_dir: {folder.path} has no config.yaml; is it a run folder?")
    try:
        preset, config, _ = folder.read_config()
        config.validate()
        learner = make_learner(config)
    except ValueError as e:
        raise RunFolderError(f"run_dir: {folder.config_path} cannot be used ({e})") from e
    if not folder.checkpoints_path.is_dir():
        raise RunFolderError(f"checkpoint: {folder.path} has no checkpoints folder yet")
    abstract = SeedChunks(learner).abstract_state(seed_keys(config.seed, config.num_seeds))
    with _quiet_orbax():
        try:
            checkpoints = Checkpoints(folder.checkpoints_path, keep=1, read_only=True)
            try:
                step = _choose_step(checkpoints, checkpoint, folder.checkpoints_path)
                step, state = checkpoints.restore(abstract, step)
            finally:
                checkpoints.close()
        except CheckpointError as e:
            raise RunFolderError(str(e)) from e
    return LoadedRun(folder.path, preset, config, state, step)


def _choose_step(checkpoints: Checkpoints, choice: str | int, directory: Path) -> int:
    steps = checkpoints.steps()
    if not steps:
        raise RunFolderError(f"checkpoint: no checkpoint found in {directory}")
    if isinstance(choice, int) or str(choice).isdigit():
        return int(choice)
    if choice == "latest":
        return steps[-1]
    if choice == "best":
        best = checkpoints.best_step()
        if best is None:
            raise RunFolderError(f"checkpoint: no checkpoint in {directory} has a score")
        return best
    raise RunFolderError(
        f"checkpoint: expected one of {', '.join(CHECKPOINT_CHOICES)} or an update number, "
        f"got {choice!r}"
    )
