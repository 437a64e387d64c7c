"""HAC's gradient steps: a bounded critic regressed on clipped one-step targets, then a
deterministic actor climbing it (DDPG-style, with no target networks, as the official code).

Target: y = r where the item is finished, else r + γ·Q(s', π(s', g), g); -H where the item is
floored (a subgoal-testing penalty, or an episode ended without the end goal); clipped to
[-H, 0]. The critic step comes first and the actor step uses the updated critic.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from hrl4in_jax.nn.goal_mlp import BoundedCritic, GoalActor
from hrl4in_jax.rl.hac_items import ACTION, HINDSIGHT_GOAL, PENALTY, Items, Reached, sample_items
from hrl4in_jax.rl.row_ring import RowRing


class Level(NamedTuple):
    """The static pieces of one level's learner."""

    actor: GoalActor
    critic: BoundedCritic
    reached: Reached  # the level's goal test (goal, achieved) -> bool
    horizon: float  # H: the penalty and the value floor
    gamma: float
    actor_lr: float
    critic_lr: float
    her_goals: int


def critic_targets(level: Level, params: dict, items: Items) -> jax.Array:
    """`[B]` targets in [-H, 0] (no gradient)."""
    next_action = level.actor.apply(params["actor"], items.next_state, items.goal)
    q_next = level.critic.apply(params["critic"], items.next_state, items.goal, next_action)
    y = items.reward + level.gamma * jnp.where(items.finished, 0.0, q_next)
    y = jnp.where(items.floor, -level.horizon, y)
    return jax.lax.stop_gradient(jnp.clip(y, -level.horizon, 0.0))


def _apply(optimizer, lr, params, opt_state, grads):
    updates, opt_state = optimizer.update(grads, opt_state, params)
    return jax.tree.map(lambda p, u: p - lr * u, params, updates), opt_state


def level_step(
    level: Level,
    optimizer: optax.GradientTransformation,
    params: dict,
    opt_state: dict,
    items: Items,
    active: jax.Array,
) -> tuple[dict, dict, dict[str, jax.Array]]:
    """One critic step then one actor step on `items`; nothing changes where not `active` (and
    the metrics are 0 there)."""
    target = critic_targets(level, params, items)

    def critic_loss(critic_params):
        q = level.critic.apply(critic_params, items.state, items.goal, items.action)
        return jnp.mean(jnp.square(q - target)), q

    (c_loss, q), c_grads = jax.value_and_grad(critic_loss, has_aux=True)(params["critic"])
    critic, critic_opt = _apply(
        optimizer, level.critic_lr, params["critic"], opt_state["critic"], c_grads
    )

    def actor_loss(actor_params):
        action = level.actor.apply(actor_params, items.state, items.goal)
        return -jnp.mean(level.critic.apply(critic, items.state, items.goal, action))

    a_loss, a_grads = jax.value_and_grad(actor_loss)(params["actor"])
    actor, actor_opt = _apply(
        optimizer, level.actor_lr, params["actor"], opt_state["actor"], a_grads
    )
    keep = lambda old, new: jax.tree.map(lambda o, n: jnp.where(active, n, o), old, new)
    new_params = keep(params, {"actor": actor, "critic": critic})
    new_opt = keep(opt_state, {"actor": actor_opt, "critic": critic_opt})
    metrics = {
        "critic_loss": c_loss,
        "actor_q": -a_loss,
        "q_mean": jnp.mean(q),
        "q_min": jnp.min(q),
        "q_max": jnp.max(q),
        "target_min": jnp.min(target),
        "target_max": jnp.max(target),
        **item_metrics(items),
    }
    # 0 where the step did not run (an empty ring's draws are meaningless)
    metrics = {k: jnp.where(active, v, 0.0) for k, v in metrics.items()}
    return new_params, new_opt, metrics


def item_metrics(items: Items) -> dict[str, jax.Array]:
    """What a batch holds: the share of each kind, the share with reward 0 among items with the
    level's real goal (hindsight action and penalty items) and with hindsight goals, and how far
    the goals lie from where their sequence began."""
    real = (items.kind == ACTION) | (items.kind == PENALTY)
    hindsight = items.kind == HINDSIGHT_GOAL
    zero = items.reward == 0.0
    share = lambda m: jnp.mean(m.astype(jnp.float32))
    mean_over = lambda x, m: jnp.sum(jnp.where(m, x, 0.0)) / jnp.maximum(jnp.sum(m), 1)
    return {
        "share_hindsight_goal": share(hindsight),
        "share_penalty": share(items.kind == PENALTY),
        "zero_reward_real_goal": mean_over(zero.astype(jnp.float32), real),
        "zero_reward_hindsight_goal": mean_over(zero.astype(jnp.float32), hindsight),
        "goal_from_start_real": mean_over(items.goal_from_start, real),
        "goal_from_start_hindsight": mean_over(items.goal_from_start, hindsight),
    }


def gradient_steps(
    key: jax.Array,
    levels: tuple[Level, ...],
    optimizer: optax.GradientTransformation,
    params: tuple[dict, ...],
    opt_states: tuple[dict, ...],
    rings: tuple[RowRing, ...],
    cumulative: tuple[jax.Array, ...],
    *,
    batch: int,
    num_steps: int,
    active: jax.Array,
) -> tuple[tuple[dict, ...], tuple[dict, ...], tuple[dict[str, jax.Array], ...]]:
    """`num_steps` steps of every level in one scan (the levels' streams are independent);
    each level's metrics are reduced over the steps (see `_over_steps`). No level moves where
    not `active` or where its ring holds no item yet."""

    def body(carry, step_key):
        params, opt_states = carry
        out_p, out_o, out_m = [], [], []
        for i, level in enumerate(levels):
            item_key = jax.random.fold_in(step_key, i)
            items, any_items = sample_items(
                item_key,
                rings[i],
                cumulative[i],
                batch,
                level.her_goals,
                level.reached,
                level.horizon,
            )
            p, o, m = level_step(
                level, optimizer, params[i], opt_states[i], items, active & any_items
            )
            out_p.append(p)
            out_o.append(o)
            out_m.append(m)
        return (tuple(out_p), tuple(out_o)), tuple(out_m)

    keys = jax.random.split(key, num_steps)
    (params, opt_states), metrics = jax.lax.scan(body, (params, opt_states), keys)
    return params, opt_states, tuple(_over_steps(m) for m in metrics)


def _over_steps(metrics: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """Each metric's mean over the steps; the minimum of minima and the maximum of maxima."""
    reduce = {"min": jnp.min, "max": jnp.max}
    return {k: reduce.get(k.rsplit("_", 1)[-1], jnp.mean)(v) for k, v in metrics.items()}


def init_params(level: Level, key: jax.Array, state: jax.Array, goal: jax.Array) -> dict:
    """Fresh actor and critic parameters for unbatched example inputs."""
    actor_key, critic_key = jax.random.split(key)
    actor = level.actor.init(actor_key, state, goal)
    action = level.actor.apply(actor, state, goal)
    return {"actor": actor, "critic": level.critic.init(critic_key, state, goal, action)}
