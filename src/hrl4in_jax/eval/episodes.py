"""The evaluation core: a batch of episodes, each run once to its end, as one `while_loop`.

Every env starts from its given first state and steps until its episode ends (no auto-reset);
finished envs are frozen and masked out of the totals, and the loop stops as soon as all are
done or after `max_steps` steps. Per-episode totals live in the loop carry; with a `pose`
function the loop also writes the trajectory (pose before every step and after the last one,
selector, subgoal and decision flags per step) into preallocated `[N, T, ...]` buffers.

Records (leaves `[N, ...]`):
- `success`, `finished` (the episode ended within `max_steps`), `length`, `return`;
- `energy`: the paper's symbolic energy, `energy_per_selector[selector]` summed over steps;
- `options`, `subgoals_reached`: options ended and how many of them reached their subgoal;
- `selector_steps` `[N, E]`: steps taken under each selector;
- `sum/<name>`: every env metric summed over the episode (e.g. the door env's collision steps);
- `first/<name>` for each of `first_true`'s metrics: the step count at which it was first true
  (1 = after the first step), 0 if never (e.g. the door env's time to grasp);
- with `pose`: `traj/<field>` `[N, T + 1, ...]`, `traj/selector` `[N, T]` (−1 after the end),
  `traj/subgoal` `[N, T, D]`, `traj/decision` `[N, T]`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.core import Env, State, select_envs
from hrl4in_jax.learners.api import EvalPolicy

Records = dict[str, jax.Array]


def _sum_dtype(x: jax.Array) -> Any:
    return jnp.int32 if x.dtype == bool else x.dtype


def run_episodes(
    env: Env,
    policy: EvalPolicy,
    params: Any,
    first: State,
    key: jax.Array,
    *,
    max_steps: int,
    energy_per_selector: np.ndarray,
    pose: Callable[[Any], dict[str, jax.Array]] | None = None,
    first_true: tuple[str, ...] = (),
) -> Records:
    """Runs the episodes that start at `first` (an unwrapped env's batched states) to their end.

    Jit it (the caller does); vmapping over `params` evaluates several seeds at once.
    """
    n = first.reward.shape[0]
    env_step = jax.vmap(env.step)
    energy_table = jnp.asarray(energy_per_selector, jnp.float32)
    num_selectors = energy_table.shape[0]
    carry0 = policy.init(params, first)
    _, _, info_shape = jax.eval_shape(policy.act, params, carry0, first, key)

    totals = {
        "success": jnp.zeros((n,), bool),
        "length": jnp.zeros((n,), jnp.int32),
        "return": jnp.zeros((n,), jnp.float32),
        "energy": jnp.zeros((n,), jnp.float32),
        "options": jnp.zeros((n,), jnp.int32),
        "subgoals_reached": jnp.zeros((n,), jnp.int32),
        "selector_steps": jnp.zeros((n, num_selectors), jnp.int32),
    }
    totals.update({f"sum/{k}": jnp.zeros(v.shape, _sum_dtype(v)) for k, v in first.metrics.items()})
    totals.update({f"first/{k}": jnp.zeros((n,), jnp.int32) for k in first_true})
    traj = {}
    if pose is not None:
        for name, x in pose(first.env_state).items():
            buffer = jnp.zeros((n, max_steps + 1, *x.shape[1:]), x.dtype)
            traj[f"traj/{name}"] = buffer.at[:, 0].set(x)
        subgoal_dim = info_shape["subgoal"].shape[-1]
        traj["traj/selector"] = jnp.full((n, max_steps), -1, jnp.int32)
        traj["traj/subgoal"] = jnp.zeros((n, max_steps, subgoal_dim), jnp.float32)
        traj["traj/decision"] = jnp.zeros((n, max_steps), bool)

    def step(loop):
        t, state, carry, done, totals, traj, key = loop
        key, act_key = jax.random.split(key)
        carry, action, info = policy.act(params, carry, state, act_key)
        nxt = env_step(state, action)
        carry, after = policy.observe(params, carry, nxt)
        live = ~done
        ended = after["option_end"] & live
        selector = info["selector"].astype(jnp.int32)
        success = nxt.metrics.get("success", nxt.terminated)
        totals = dict(totals)
        totals["success"] = totals["success"] | (live & success)
        totals["length"] = totals["length"] + live
        totals["return"] = totals["return"] + jnp.where(live, nxt.reward, 0.0)
        totals["energy"] = totals["energy"] + jnp.where(live, energy_table[selector], 0.0)
        totals["options"] = totals["options"] + ended
        totals["subgoals_reached"] = totals["subgoals_reached"] + (ended & after["reached"])
        one_hot = jax.nn.one_hot(selector, num_selectors, dtype=jnp.int32)  # [N, E]
        totals["selector_steps"] = totals["selector_steps"] + one_hot * live[:, None]
        for k, v in nxt.metrics.items():
            totals[f"sum/{k}"] = totals[f"sum/{k}"] + jnp.where(live, v, 0).astype(_sum_dtype(v))
        for k in first_true:
            new = live & nxt.metrics[k] & (totals[f"first/{k}"] == 0)
            totals[f"first/{k}"] = jnp.where(new, t + 1, totals[f"first/{k}"])
        state = select_envs(live, nxt, state)
        if pose is not None:
            traj = dict(traj)
            for name, x in pose(state.env_state).items():
                traj[f"traj/{name}"] = traj[f"traj/{name}"].at[:, t + 1].set(x)
            traj["traj/selector"] = (
                traj["traj/selector"].at[:, t].set(jnp.where(live, selector, -1))
            )
            traj["traj/subgoal"] = traj["traj/subgoal"].at[:, t].set(info["subgoal"])
            traj["traj/decision"] = traj["traj/decision"].at[:, t].set(info["decision"] & live)
        return t + 1, state, carry, done | (live & nxt.done), totals, traj, key

    def running(loop):
        t, done = loop[0], loop[3]
        return (t < max_steps) & ~jnp.all(done)

    start = (jnp.int32(0), first, carry0, jnp.zeros((n,), bool), totals, traj, key)
    _, _, _, done, totals, traj, _ = jax.lax.while_loop(running, step, start)
    return {**totals, "finished": done, **traj}
