"""Where a run's arrays live: a 1-d mesh of devices and how the train states are split over it.

Layout `envs`: every seed's env batch (env states, recurrent states, options) is cut into equal
contiguous blocks, one per device; params and optimizer states are replicated. Layout `seeds`:
whole seeds per device. Either way the compiled program is the single-device one with sharded
inputs: XLA's partitioner keeps each device on its own envs (the PPO minibatches are dealt
shard-locally) and inserts the all-reduces of the gradients, advantage statistics and metrics.
The numbers therefore match a single device up to the order of float reductions.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from hrl4in_jax.config import TrainConfig

AXIS = "devices"


@dataclasses.dataclass(frozen=True)
class Placement:
    """A mesh over `num_devices` devices and the layout of the train states on it."""

    mesh: Mesh
    layout: str = "envs"

    @property
    def num_devices(self) -> int:
        return self.mesh.size

    @property
    def replicated(self) -> NamedSharding:
        return NamedSharding(self.mesh, PartitionSpec())

    def state_shardings(self, abstract_state: Any, env_batched: Any) -> Any:
        """Shardings of a seed-stacked train state (leaves `[S, ...]`).

        `env_batched` is a pytree of bools like the state: True where axis 1 is the env batch.
        """
        if self.layout == "seeds":
            whole_seeds = NamedSharding(self.mesh, PartitionSpec(AXIS))
            return jax.tree.map(lambda _: whole_seeds, abstract_state)
        envs = NamedSharding(self.mesh, PartitionSpec(None, AXIS))
        return jax.tree.map(
            lambda _, b: envs if b else self.replicated, abstract_state, env_batched
        )

    def check(self, config: TrainConfig) -> None:
        """One-line ValueError naming the field when `config`'s batch does not split evenly."""
        check_split(config, self.num_devices, self.layout)


def check_split(config: TrainConfig, devices: int, layout: str) -> None:
    """Raises a one-line ValueError naming the field when `config` cannot be split over
    `devices` in `layout` (whole seeds per device, or equal blocks of every minibatch)."""
    if layout == "seeds":
        if config.num_seeds % devices:
            raise ValueError(
                f"num_seeds: expected a multiple of the {devices} devices with "
                f"mesh_layout=seeds, got {config.num_seeds} (or pass fewer --devices)"
            )
        return
    for name, minibatches in minibatch_counts(config):
        if config.num_envs % (devices * minibatches):
            raise ValueError(
                f"num_envs: expected a multiple of devices × {name}.num_minibatches = "
                f"{devices} × {minibatches} = {devices * minibatches} with mesh_layout=envs, "
                f"got {config.num_envs} (or pass fewer --devices)"
            )


def minibatch_counts(config: TrainConfig) -> list[tuple[str, int]]:
    """`(section, num_minibatches)` of every learner level `config` trains."""
    counts = [("ppo", config.ppo.num_minibatches)]
    if config.algo == "hrl4in":
        counts.append(("hrl.hl", config.hrl.hl.num_minibatches))
    return counts


def make_placement(devices: int = 1, layout: str = "envs") -> Placement:
    """The first `devices` devices of all processes (0: every one) in a 1-d mesh."""
    available = jax.devices()
    if devices > len(available):
        raise ValueError(
            f"devices: expected at most the {len(available)} visible "
            f"{available[0].platform.upper()} devices, got {devices}"
        )
    chosen = available[: devices or len(available)]
    return Placement(Mesh(np.array(chosen), (AXIS,)), layout)
