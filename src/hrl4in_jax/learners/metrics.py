"""Metrics every learner reports: finished-episode statistics and the non-finite guard."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from hrl4in_jax.learners.api import Metrics


def episode_metrics(metrics: dict[str, jax.Array]) -> Metrics:
    """Count and means of the episodes that finished in a rollout (0 where none did), and as
    `env/<name>` the mean over all steps of each of the env's own metrics (e.g. the door env's
    `grasped`: the share of steps spent grasping)."""
    done = metrics["episode_done"].astype(jnp.float32)  # [T, N]
    count = jnp.sum(done)
    mean = lambda x: jnp.sum(x.astype(jnp.float32) * done) / jnp.maximum(count, 1.0)
    own = {k: v for k, v in metrics.items() if not k.startswith("episode_")}
    return {
        "episodes": count,
        "episode_return": mean(metrics["episode_return"]),
        "episode_length": mean(metrics["episode_length"]),
        "success": mean(metrics["episode_success"]),
        **{f"env/{k}": jnp.mean(v.astype(jnp.float32)) for k, v in own.items()},
    }


def all_finite(tree: Any) -> jax.Array:
    """True when every leaf of `tree` is finite (the non-finite guard of the metrics)."""
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree)]))
