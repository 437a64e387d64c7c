"""The batch evaluator on the door env, driven by the scripted expert: its episodes, successes
and stage times equal the expert's own step-by-step loop through the session's jitted door step
(the one the expert's test uses, so only the evaluator's program is compiled here)."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs import registry
from hrl4in_jax.envs.door import entry, interface
from hrl4in_jax.eval import EvalPolicy, run_episodes, summarize
from hrl4in_jax.learners.api import whole_body_info
from hrl4in_jax.rl.agent import no_options

YAWS, MAX_STEPS, STAGES = (0.3, -2.2), 400, entry.ENTRY.first_true


def expert_loop(reset_to, step, expert, keys) -> list[dict]:
    """Each episode as a Python loop over the jitted, unbatched step."""
    act, episodes = registry.jit("door", expert.__call__), []
    for yaw, key in zip(YAWS, keys, strict=True):
        state, ex, first = reset_to(jnp.float32(yaw), key), expert.init(), {}
        for t in range(1, MAX_STEPS + 1):
            action, ex = act(ex, state)
            state = step(state, action)
            for name in STAGES:
                if name not in first and bool(state.metrics[name]):
                    first[name] = t
            if bool(state.done):
                break
        episodes.append({"success": bool(state.metrics["success"]), "length": t, "first": first})
    return episodes


def expert_policy(expert) -> EvalPolicy:
    def act(params, carry, state, key):
        action, carry = jax.vmap(expert.__call__)(carry, state)
        return carry, action, whole_body_info(len(YAWS), interface.BASE_ARM)

    return EvalPolicy(
        init=lambda params, first: jax.vmap(lambda _: expert.init())(jnp.arange(len(YAWS))),
        act=act,
        observe=no_options,
    )


def test_the_evaluator_times_the_experts_stages(door_env, door_reset_to, door_step, door_expert):
    keys = jax.random.split(jax.random.PRNGKey(5), len(YAWS))
    reference = expert_loop(door_reset_to, door_step, door_expert, keys)
    first = jax.vmap(door_env.reset_to)(jnp.asarray(YAWS, jnp.float32), keys)
    run = registry.jit(
        "door",
        lambda f: run_episodes(
            door_env, expert_policy(door_expert), (), f, jax.random.PRNGKey(0),
            max_steps=MAX_STEPS, energy_per_selector=interface.SUBGOAL_SPACE.energy,
            first_true=STAGES,
        )
    )  # fmt: skip
    records = jax.device_get(run(first))
    summary = summarize(records, interface.SUBGOAL_SPACE.selector_names, stages=STAGES)
    for i, expected in enumerate(reference):
        assert expected["success"] and records["success"][i]
        assert records["length"][i] == expected["length"]
        for name in STAGES:
            assert records[f"first/{name}"][i] == expected["first"][name], (i, name)
    grasp, door_open, goal = (np.asarray(records[f"first/{n}"]) for n in STAGES)
    assert np.all((grasp > 0) & (grasp < door_open) & (door_open <= goal))
    assert summary["success_rate"] == 1.0 and summary["reached/door_open"] == 1.0
    assert summary["time_to/success"] == np.mean([e["length"] for e in reference])
    assert summary["energy_saving"] == 0.0 and summary["selector_usage"]["base+arm"] == 1.0
