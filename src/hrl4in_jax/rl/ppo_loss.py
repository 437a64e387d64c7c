"""The PPO objective of one minibatch: clipped surrogate, clipped value loss, entropy bonus.

Pure over arrays of any shape (`[T, B]` for recurrent minibatches); an optional `mask` restricts
every mean to the entries that count (e.g. the high level's decision steps). Advantages are
normalised per minibatch over the masked entries. `recurrent_ppo_loss` is the objective of a
minibatch of whole sequences, replayed through the recurrent actor-critic.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from hrl4in_jax.nn.actor_critic import ActorCritic, unroll

ADV_EPS = 1e-8


def masked_mean(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Mean of `x` over the entries where `mask` is true (all entries without a mask)."""
    if mask is None:
        return jnp.mean(x)
    m = mask.astype(x.dtype)
    return jnp.sum(x * m) / jnp.maximum(jnp.sum(m), 1.0)


def normalize_advantages(adv: jax.Array, mask: jax.Array | None = None) -> jax.Array:
    """(A − mean) / (std + 1e-8) over the masked entries."""
    mean = masked_mean(adv, mask)
    std = jnp.sqrt(masked_mean((adv - mean) ** 2, mask))
    return (adv - mean) / (std + ADV_EPS)


def ppo_objective(
    log_prob: jax.Array,
    old_log_prob: jax.Array,
    advantages: jax.Array,
    value: jax.Array,
    old_value: jax.Array,
    returns: jax.Array,
    entropy: jax.Array,
    *,
    clip_eps: float | jax.Array,
    vf_coef: float,
    ent_coef: float,
    mask: jax.Array | None = None,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Total loss `policy + vf_coef·value − ent_coef·entropy` and its parts.

    The value loss is `0.5·max((v − R)², (v_clip − R)²)` with `v_clip` within ±`clip_eps` of the
    rollout's value. Metrics: the three loss terms, the total, approximate KL (the (r − 1) −
    log r estimator), the fraction of clipped ratios, and max |ratio − 1| (0 on a minibatch
    replayed with the rollout's parameters).
    """
    adv = normalize_advantages(advantages, mask)
    log_ratio = log_prob - old_log_prob
    ratio = jnp.exp(log_ratio)
    surrogate = jnp.minimum(ratio * adv, jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * adv)
    policy_loss = -masked_mean(surrogate, mask)

    value_clipped = old_value + jnp.clip(value - old_value, -clip_eps, clip_eps)
    value_err = jnp.maximum((value - returns) ** 2, (value_clipped - returns) ** 2)
    value_loss = 0.5 * masked_mean(value_err, mask)

    entropy_mean = masked_mean(entropy, mask)
    total = policy_loss + vf_coef * value_loss - ent_coef * entropy_mean

    dev = jnp.abs(ratio - 1.0)
    metrics = {
        "loss/total": total,
        "loss/policy": policy_loss,
        "loss/value": value_loss,
        "loss/entropy": entropy_mean,
        "approx_kl": masked_mean((ratio - 1.0) - log_ratio, mask),
        "clip_frac": masked_mean((dev > clip_eps).astype(jnp.float32), mask),
        "ratio_max_dev": jnp.max(dev if mask is None else jnp.where(mask, dev, 0.0)),
    }
    return total, metrics


def recurrent_ppo_loss(
    model: ActorCritic,
    params: Any,
    hidden0: jax.Array,
    obs: dict[str, jax.Array],
    reset: jax.Array,
    action: Any,
    old_log_prob: jax.Array,
    old_value: jax.Array,
    advantages: jax.Array,
    returns: jax.Array,
    *,
    clip_eps: float | jax.Array,
    vf_coef: float,
    ent_coef: float,
    mask: jax.Array | None = None,
    keep: jax.Array | None = None,
    steps: jax.Array | None = None,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """`ppo_objective` of sequences `[T, B, ...]` replayed from `hidden0 [B, G]` (see `unroll`;
    `keep` gates the recurrent state as in the rollout, `mask` the entries that count, `steps`
    stops the replay after the entries that count where they come first)."""
    _, dist, value = unroll(model, params, hidden0, obs, reset, keep, steps)
    return ppo_objective(
        dist.log_prob(action),
        old_log_prob,
        advantages,
        value,
        old_value,
        returns,
        dist.entropy(),
        clip_eps=clip_eps,
        vf_coef=vf_coef,
        ent_coef=ent_coef,
        mask=mask,
    )
