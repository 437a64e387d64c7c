"""Checkpoints of the whole train state (all seeds) through orbax's `CheckpointManager`.

Each checkpoint is written to a temporary folder and renamed when complete (orbax's atomic save),
so an interrupted save never replaces a good checkpoint. The last `keep` checkpoints are kept,
plus the best one by success, then return (`score_of`). Zero-size arrays (e.g. MJX data of
a model without actuator activations), which orbax cannot write, are saved as empty nodes and
restored as zeros of their shape.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import orbax.checkpoint as ocp
from orbax.checkpoint.checkpoint_managers import AnyPreservationPolicy, BestN, LatestN

from hrl4in_jax.binomial import wilson_interval


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable or does not fit this config's train state."""


def score_of(metrics: dict[str, float]) -> tuple[float, float]:
    """Ranking key of a checkpoint, higher is better: the Wilson lower bound of its chunk's mean
    success over the chunk's episodes (so 2 successes of 2 episodes, 0.34, rank below 990 of
    1000), then mean return. Without an episode count the success counts as it is."""
    success, episodes = metrics["success"], metrics.get("episodes", math.inf)
    if math.isfinite(success) and math.isfinite(episodes):
        success = wilson_interval(success * episodes, episodes)[0]
    return success, metrics["return"]


class Checkpoints:
    """The checkpoints of one run folder: `save` after good chunks, `restore` on resume.

    With `read_only` (evaluation) nothing in the folder is created, cleaned up or deleted.
    """

    def __init__(self, directory: Path, keep: int, read_only: bool = False):
        options = ocp.CheckpointManagerOptions(
            read_only=read_only,
            create=not read_only,
            cleanup_tmp_directories=not read_only,  # the unfinished saves of a crash or full disk
            best_fn=score_of,
            best_mode="max",
            preservation_policy=AnyPreservationPolicy(
                [
                    LatestN(n=keep),
                    BestN(get_metric_fn=score_of, n=1, keep_checkpoints_without_metrics=False),
                ]
            ),
        )
        self.directory = Path(directory).absolute()
        try:
            self._manager = ocp.CheckpointManager(self.directory, options=options)
        except Exception as e:  # a damaged step folder fails while orbax lists the steps
            raise CheckpointError(
                f"checkpoint: cannot read the checkpoints in {self.directory} ({_reason(e)})"
            ) from e

    def steps(self) -> list[int]:
        return sorted(self._manager.all_steps())

    def latest_step(self) -> int | None:
        return self._manager.latest_step()

    def best_step(self) -> int | None:
        return self._manager.best_step()

    def save(
        self,
        step: int,
        train_state: Any,
        success: float,
        ret: float,
        episodes: float = math.inf,
    ) -> None:
        """Starts an asynchronous save of `train_state` as update `step`, ranked by `score_of`
        of its chunk's mean success and return and the `episodes` behind them."""
        scores = {"success": _finite_or_worst(success), "return": _finite_or_worst(ret)}
        if math.isfinite(episodes):
            scores["episodes"] = float(episodes)
        saved = jax.tree.map(lambda x: None if _empty(x) else x, train_state)
        self._manager.save(step, args=ocp.args.StandardSave(saved), metrics=scores)

    def restore(self, abstract_state: Any, step: int | None = None) -> tuple[int, Any]:
        """`(step, train_state)` of `step` (default: the latest), shaped like `abstract_state`.

        Leaves are placed by the abstract leaves' shardings (the first device where one has none).
        """
        steps = self.steps()
        if not steps:
            raise CheckpointError(f"checkpoint: no checkpoint found in {self.directory}")
        step = steps[-1] if step is None else step
        if step not in steps:
            raise CheckpointError(
                f"checkpoint: no step {step} in {self.directory}; saved steps are {steps}"
            )
        target = jax.tree.map(lambda x: None if _empty(x) else _placed(x), abstract_state)
        try:
            restored = self._manager.restore(step, args=ocp.args.StandardRestore(target))
        except Exception as e:  # orbax raises many types for unreadable or mismatched data
            raise CheckpointError(
                f"checkpoint: step {step} in {self.directory} cannot be restored "
                f"({_reason(e)}); saved steps are {steps}"
            ) from e
        return step, _with_empty(abstract_state, restored)

    def wait(self) -> None:
        """Blocks until pending saves are on disk."""
        self._manager.wait_until_finished()

    def close(self) -> None:
        self._manager.close()


def _reason(e: BaseException) -> str:
    """The first line of the innermost explicit cause: orbax wraps a failed read of a damaged
    file in an exception that names only array indices, its cause names the array and file."""
    while e.__cause__ is not None:
        e = e.__cause__
    first_line = (str(e).strip().splitlines() or [""])[0][:200]
    return f"{type(e).__name__}: {first_line}"


def _finite_or_worst(x: float) -> float:
    return float(x) if math.isfinite(x) else -math.inf


def _placed(leaf: Any) -> jax.ShapeDtypeStruct:
    sharding = getattr(leaf, "sharding", None)
    if sharding is None:
        sharding = jax.sharding.SingleDeviceSharding(jax.devices()[0])
    return jax.ShapeDtypeStruct(leaf.shape, leaf.dtype, sharding=sharding)


def _empty(leaf: Any) -> bool:
    return 0 in leaf.shape


def _with_empty(abstract_state: Any, restored: Any) -> Any:
    """`restored` with zeros of the abstract shape (and placement) where it holds empty nodes."""
    leaves, treedef = jax.tree.flatten(abstract_state)
    got = jax.tree.leaves(restored, is_leaf=lambda x: x is None)
    filled = [
        jnp.zeros(a.shape, a.dtype, device=_placed(a).sharding) if g is None else g
        for a, g in zip(leaves, got, strict=True)
    ]
    return jax.tree.unflatten(treedef, filled)
