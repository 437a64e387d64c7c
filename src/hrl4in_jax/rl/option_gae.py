"""GAE for the high level over decision steps, from per-env-step storage.

The HL acts only where an option starts (`decision`), but its data are stored at every env step
so the rollout stays one dense scan. This reverse scan moves its carry only at decisions and gives
the same advantages as GAE over each env's compacted list of the options that end in the rollout
(the authors' asynchronous storage; tested against a numpy port of it).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def option_gae(
    decision: jax.Array,
    rewards: jax.Array,
    terminated: jax.Array,
    truncated: jax.Array,
    values: jax.Array,
    final_values: jax.Array,
    last_value: jax.Array,
    gamma: float,
    gae_lambda: float,
    *,
    steps: jax.Array,
    trained: jax.Array,
    smdp: bool = False,
    timeout_terminal: bool = False,
) -> tuple[jax.Array, jax.Array]:
    """Advantages and returns of the `trained` decisions (zero elsewhere).

    All inputs are `[T, N]` except `last_value` `[N]`, the HL value at the observation after the
    last step. An option's reward is the undiscounted sum of env rewards over its rows; its
    discount is γ (`smdp=False`, the authors') or γ^k for its k env steps (`steps` per row). A
    decision outside `trained` (an option still running at the end, deferred) gets
    nothing and passes on only its value: the option before it bootstraps from that value, with
    no GAE tail. On truncation an option bootstraps from `final_values` (the HL value of the
    pre-reset observation) unless `timeout_terminal`.
    """
    truncated = jnp.logical_and(truncated, jnp.logical_not(terminated))
    end_value = jnp.where(truncated & (not timeout_terminal), final_values, 0.0)
    done = jnp.logical_or(terminated, truncated)

    def body(carry, step):
        acc_r, acc_k, boot_v, boot_adv = carry
        dec, train, r, k, d, v, v_end = step
        acc_r = jnp.where(d, r, r + acc_r)
        acc_k = jnp.where(d, k, acc_k + k)
        boot_v = jnp.where(d, v_end, boot_v)
        boot_adv = jnp.where(d, 0.0, boot_adv)
        discount = gamma ** acc_k.astype(jnp.float32) if smdp else jnp.full_like(acc_r, gamma)
        delta = acc_r + discount * boot_v - v
        adv = delta + discount * gae_lambda * boot_adv
        new_carry = (
            jnp.where(dec, 0.0, acc_r),
            jnp.where(dec, 0, acc_k),
            jnp.where(dec, v, boot_v),
            jnp.where(dec, jnp.where(train, adv, 0.0), boot_adv),
        )
        return new_carry, jnp.where(train, adv, 0.0)

    zeros = jnp.zeros_like(last_value)
    init = (zeros, jnp.zeros(last_value.shape, jnp.int32), last_value, zeros)
    rows = (decision, trained, rewards, steps, done, values, end_value)
    _, advantages = jax.lax.scan(body, init, rows, reverse=True)
    returns = jnp.where(trained, advantages + values, 0.0)
    return advantages, returns
