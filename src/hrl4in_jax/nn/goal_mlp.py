"""HAC's networks: a deterministic goal-conditioned actor and a critic bounded to [-H, 0].

Both are plain ReLU MLPs over the concatenated inputs (HAC has no recurrence and no image
encoder). The actor's output is `mid + half_range · tanh(·)`, inside its action box; the critic's
`-H · sigmoid(· + offset)`, with the offset chosen so that an untrained critic (output ≈ 0 before
the sigmoid) says `Q_INIT`: slightly optimistic, as in the official code.
"""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

Q_INIT = -0.067  # the official critic's initial value


class MLP(nn.Module):
    """Dense + ReLU for each of `hidden`, then a linear layer of `out` units."""

    hidden: tuple[int, ...]
    out: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for i, width in enumerate(self.hidden):
            x = nn.relu(nn.Dense(width, name=f"hidden{i}")(x))
        return nn.Dense(self.out, name="out")(x)


class GoalActor(nn.Module):
    """`(state [..., S], goal [..., G]) -> action [..., D]` inside `mid ± half_range`."""

    mid: Sequence[float]
    half_range: Sequence[float]
    hidden: tuple[int, ...] = (64, 64, 64)

    @nn.compact
    def __call__(self, state: jax.Array, goal: jax.Array) -> jax.Array:
        mid = jnp.asarray(self.mid, jnp.float32)
        half = jnp.asarray(self.half_range, jnp.float32)
        x = MLP(self.hidden, mid.shape[0], name="mlp")(jnp.concatenate([state, goal], axis=-1))
        return mid + half * jnp.tanh(x)


def q_offset(horizon: float) -> float:
    """The pre-sigmoid offset with `-horizon · sigmoid(offset) = Q_INIT`."""
    return float(-np.log(horizon / -Q_INIT - 1.0))


class BoundedCritic(nn.Module):
    """`(state, goal, action) -> Q [...]` in (-horizon, 0)."""

    horizon: float
    hidden: tuple[int, ...] = (64, 64, 64)

    @nn.compact
    def __call__(self, state: jax.Array, goal: jax.Array, action: jax.Array) -> jax.Array:
        x = jnp.concatenate([state, goal, action], axis=-1)
        logit = MLP(self.hidden, 1, name="mlp")(x)[..., 0]
        return -self.horizon * jax.nn.sigmoid(logit + q_offset(self.horizon))
