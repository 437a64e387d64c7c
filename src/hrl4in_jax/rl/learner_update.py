"""One recurrent PPO learner's update from its rollout sequences: schedules, replay loss, epochs.

Shared by flat PPO and by each HRL4IN level, which differ only in what they store: the HL's
entries count at decisions only (`mask`) and its recurrent state moves only there (`keep`), so
they are packed to the front of each env's sequence and its replays stop after them.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

from hrl4in_jax.config import PPOConfig
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.rl.ppo_loss import recurrent_ppo_loss
from hrl4in_jax.rl.ppo_update import ppo_epochs


@struct.dataclass
class Sequences:
    """A learner's rollout data, leaves `[T, N, ...]`, with the targets GAE gave it."""

    obs: dict[str, jax.Array]
    reset: jax.Array  # the recurrent state is zeroed before these steps
    action: Any
    log_prob: jax.Array
    value: jax.Array
    advantages: jax.Array
    returns: jax.Array
    mask: jax.Array | None = None  # the entries that count (all when None)
    keep: jax.Array | None = None  # where the recurrent state moves (everywhere when None)
    packed: bool = struct.field(pytree_node=False, default=False)  # `mask` is each env's prefix


def pack_counted(seqs: Sequences) -> Sequences:
    """Each env's entries that count (`mask`) moved to the front, in order, so replays can stop
    after the longest run of them. Exact where the others neither move nor reset the recurrent
    state (the HL between decisions); after packing, those do neither by construction."""
    order = jnp.argsort(jnp.logical_not(seqs.mask).astype(jnp.int32), axis=0, stable=True)

    def take(x):  # [T, N, ...], counted steps first
        index = order.reshape(order.shape + (1,) * (x.ndim - 2))
        return jnp.take_along_axis(x, index, axis=0)

    seqs = jax.tree.map(take, seqs)
    keep = seqs.mask if seqs.keep is None else seqs.keep & seqs.mask
    return seqs.replace(reset=seqs.reset & seqs.mask, keep=keep, packed=True)


def linear_decay(value: float, update: jax.Array, num_updates: int, anneal: bool) -> jax.Array:
    """`value·(1 − update/num_updates)` when annealing (the authors' schedule), else `value`."""
    if not anneal:
        return jnp.float32(value)
    return jnp.float32(value) * (1.0 - update.astype(jnp.float32) / num_updates)


def ppo_learner_update(
    ppo: PPOConfig,
    model: ActorCritic,
    optimizer: optax.GradientTransformation,
    params: Any,
    opt_state: Any,
    hidden0: jax.Array,
    seqs: Sequences,
    *,
    key: jax.Array,
    update: jax.Array,
    num_updates: int,
) -> tuple[Any, Any, dict[str, jax.Array]]:
    """PPO epochs × minibatches over `seqs` replayed from `hidden0 [N, G]` at update `update`.

    Returns new params, optimizer state and metrics (leaves `[E, M]`, plus the `lr` and
    `clip_eps` scalars used).
    """
    lr = linear_decay(ppo.lr, update, num_updates, ppo.anneal_lr)
    clip_eps = linear_decay(ppo.clip_eps, update, num_updates, ppo.anneal_clip)

    def loss_fn(params, hidden0_mb, mb: Sequences):
        return recurrent_ppo_loss(
            model,
            params,
            hidden0_mb,
            mb.obs,
            mb.reset,
            mb.action,
            mb.log_prob,
            mb.value,
            mb.advantages,
            mb.returns,
            clip_eps=clip_eps,
            vf_coef=ppo.vf_coef,
            ent_coef=ppo.ent_coef,
            mask=mb.mask,
            keep=mb.keep,
            steps=jnp.max(jnp.sum(mb.mask, axis=0)) if mb.packed else None,
        )

    params, opt_state, metrics = ppo_epochs(
        key,
        params,
        opt_state,
        optimizer,
        loss_fn,
        hidden0,
        seqs,
        lr=lr,
        num_epochs=ppo.update_epochs,
        num_minibatches=ppo.num_minibatches,
    )
    return params, opt_state, dict(metrics, lr=lr, clip_eps=clip_eps)


def sgd_summary(metrics: dict[str, jax.Array], prefix: str = "") -> dict[str, jax.Array]:
    """Scalars of `ppo_learner_update`'s metrics: means over epochs × minibatches, the largest
    |ratio − 1|, and that of the very first minibatch (0 when the replay matches the rollout)."""
    summary = {f"{prefix}{k}": jnp.mean(v) for k, v in metrics.items() if k != "ratio_max_dev"}
    summary[f"{prefix}ratio_max_dev"] = jnp.max(metrics["ratio_max_dev"])
    summary[f"{prefix}ratio_dev_first"] = metrics["ratio_max_dev"][0, 0]
    return summary
