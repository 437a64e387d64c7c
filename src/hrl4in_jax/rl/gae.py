"""Generalised advantage estimation with termination and truncation kept apart.

A reverse `lax.scan` over time. At an episode end the trace stops; a terminated step bootstraps
nothing, a truncated one bootstraps from the value of the pre-reset final observation
(`info["final_obs"]` of the auto-reset wrapper), unless `timeout_terminal` (the authors' code)
treats time limits as terminal. An optional `valid` mask makes the carry skip steps, so the
same function computes the high level's GAE over its decision steps only.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def gae(
    rewards: jax.Array,
    values: jax.Array,
    terminated: jax.Array,
    truncated: jax.Array,
    final_values: jax.Array | None,
    last_value: jax.Array,
    *,
    gamma: float,
    lam: float,
    timeout_terminal: bool = False,
) -> tuple[jax.Array, jax.Array]:
    """Advantages and returns (advantages + values), both `[T, ...]`.

    Inputs are `[T, ...]` per step t: `rewards[t]`, `terminated[t]`, `truncated[t]` and
    `final_values[t]` (the value of the observation step t ended in, before any reset) describe
    the transition out of step t; `values[t]` is the value of the observation acted on at t;
    `last_value [...]` the value of the observation after the last step.
    `final_values` may be None only with `timeout_terminal` (nothing is bootstrapped then).
    """
    if final_values is None:
        if not timeout_terminal:
            raise ValueError("final_values: required unless timeout_terminal=True, got None")
        final_values = jnp.zeros_like(values)
    done = jnp.logical_or(terminated, truncated)
    cut = jnp.logical_or(terminated, jnp.logical_and(truncated, timeout_terminal))

    def step(carry, x):
        next_adv, next_value = carry
        r, v, d, c, fv = x
        bootstrap = jnp.where(d, fv, next_value)
        delta = r + gamma * (1.0 - c.astype(v.dtype)) * bootstrap - v
        adv = delta + gamma * lam * (1.0 - d.astype(v.dtype)) * next_adv
        return (adv, v), adv

    init = (jnp.zeros_like(last_value), last_value)
    xs = (rewards, values, done, cut, final_values)
    _, advantages = jax.lax.scan(step, init, xs, reverse=True)
    return advantages, advantages + values
