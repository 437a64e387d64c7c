"""What every learner gives the run layer: pure `init` and `update` functions of one seed.

The run layer vmaps them over seeds, jits `run_updates` once for a chunk of K updates, and does
logging and checkpointing between chunks; nothing inside reaches the host.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax

Metrics = dict[str, jax.Array]


def nothing_env_batched(state: Any) -> Any:
    """For learners without an env batch in their state: every leaf is replicated."""
    return jax.tree.map(lambda _: False, state)


class Learner(NamedTuple):
    """`init(key) -> train_state`; `update(train_state) -> (train_state, metrics)`.

    `train_state` is a pytree holding everything a run needs to continue exactly (params,
    optimizer states, env states, recurrent states, RNG keys, the update counter); `metrics` is a
    flat dict of scalars describing that update (losses, finished-episode statistics, ...).
    """

    init: Callable[[jax.Array], Any]
    update: Callable[[Any], tuple[Any, Metrics]]
    env_batched: Callable[[Any], Any] = nothing_env_batched
    """`env_batched(train_state)`: bools like the state, True on the leaves whose leading axis is
    the env batch (what a mesh splits over devices); by default no leaf is."""


def env_batched_fields(state: Any, batched: Any) -> Any:
    """Bools like `state`: `batched` (a pytree prefix of it, bools) broadcast over its leaves."""
    return jax.tree.map(lambda b, sub: jax.tree.map(lambda _: b, sub), batched, state)


def run_updates(learner: Learner, train_state: Any, num_updates: int) -> tuple[Any, Metrics]:
    """`num_updates` updates as one `lax.scan`; metrics come back stacked, leaves `[K]`."""

    def body(state, _):
        return learner.update(state)

    return jax.lax.scan(body, train_state, None, length=num_updates)
