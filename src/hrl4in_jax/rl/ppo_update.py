"""PPO's epochs × minibatches of gradient steps over whole env sequences.

Each epoch deals the envs into M minibatches; a minibatch holds every step of its envs
(`[T, N/M, ...]`) and their hidden state at the rollout start, so the loss can replay the
recurrent network exactly as it ran. The deal is shard-local: the envs form N/M groups of M
neighbours and each minibatch takes one env of every group, drawn by a random permutation per
group. A contiguous block of whole groups (one device's share of the env batch) thus feeds every
minibatch equally without moving data between devices, and the minibatches are the same whatever
the number of devices. Generic over the loss, the data pytree and the hidden
pytree, so each HRL4IN level and the flat baseline use the same loop.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import optax

ADAM_EPS = 1e-5

LossFn = Callable[[Any, Any, Any], tuple[jax.Array, dict[str, jax.Array]]]


def global_norm(tree: Any) -> jax.Array:
    """The L2 norm of all leaves together (what the gradient clip compares to its limit)."""
    return jnp.sqrt(sum(jnp.sum(jnp.square(x)) for x in jax.tree.leaves(tree)))


def make_optimizer(max_grad_norm: float) -> optax.GradientTransformation:
    """Global grad-norm clip, then Adam's scaling (eps 1e-5); the step size is applied apart.

    The learning rate is not part of the optimizer state, so it can follow the update counter
    (linear decay) and a frozen level can skip updates entirely.
    """
    return optax.chain(optax.clip_by_global_norm(max_grad_norm), optax.scale_by_adam(eps=ADAM_EPS))


def ppo_epochs(
    key: jax.Array,
    params: Any,
    opt_state: Any,
    optimizer: optax.GradientTransformation,
    loss_fn: LossFn,
    hidden0: Any,
    batch: Any,
    *,
    lr: float | jax.Array,
    num_epochs: int,
    num_minibatches: int,
) -> tuple[Any, Any, dict[str, jax.Array]]:
    """Runs the epochs; returns new params, optimizer state and metrics with leaves `[E, M]`.

    `hidden0` leaves are `[N, ...]` (one per env), `batch` leaves `[T, N, ...]`;
    `loss_fn(params, hidden0_mb, batch_mb) -> (loss, metrics)`. `grad_norm` (before clipping) is
    added to the metrics.
    """
    num_envs = jax.tree.leaves(hidden0)[0].shape[0]
    size = num_envs // num_minibatches
    grad_fn = jax.value_and_grad(loss_fn, has_aux=True)

    def minibatch(carry, data):
        params, opt_state = carry
        h, b = data
        (_, metrics), grads = grad_fn(params, h, b)
        metrics = dict(metrics, grad_norm=global_norm(grads))
        updates, opt_state = optimizer.update(grads, opt_state, params)
        params = jax.tree.map(lambda p, u: p - lr * u, params, updates)
        return (params, opt_state), metrics

    def deal_envs(x, order):  # [N, ...] -> [M, N/M, ...]
        groups = x.reshape(size, num_minibatches, *x.shape[1:])
        index = order.reshape(order.shape + (1,) * (x.ndim - 1))
        return jnp.moveaxis(jnp.take_along_axis(groups, index, axis=1), 1, 0)

    def deal_steps(x, order):  # [T, N, ...] -> [M, T, N/M, ...]
        groups = x.reshape(x.shape[0], size, num_minibatches, *x.shape[2:])
        index = order.reshape((1,) + order.shape + (1,) * (x.ndim - 2))
        return jnp.moveaxis(jnp.take_along_axis(groups, index, axis=2), 2, 0)

    def epoch(carry, epoch_key):
        # order[g, m]: the member of group g (envs g·M … g·M+M−1) that minibatch m takes
        order = jnp.argsort(jax.random.uniform(epoch_key, (size, num_minibatches)), axis=1)
        h = jax.tree.map(lambda x: deal_envs(x, order), hidden0)
        b = jax.tree.map(lambda x: deal_steps(x, order), batch)
        return jax.lax.scan(minibatch, carry, (h, b))

    keys = jax.random.split(key, num_epochs)
    (params, opt_state), metrics = jax.lax.scan(epoch, (params, opt_state), keys)
    return params, opt_state, metrics
