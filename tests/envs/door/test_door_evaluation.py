"""The batch evaluator on the door env, driven by the scripted expert: its episodes, successes
and stage times equal the expert's own step-by-step loop (the reference of the expert's test)."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.envs.door import entry, interface
from hrl4in_jax.eval import EvalPolicy, run_episodes, summarize
from hrl4in_jax.learners.api import no_options, whole_body_info

YAWS = (0.3, -2.2)
MAX_STEPS = 400


def _reference(door_reset_to, door_step, door_expert, yaw, key):
    """One expert episode as a Python loop: (success, length, first step of each stage)."""
    act = jax.jit(door_expert.__call__)
    state, ex, first = door_reset_to(jnp.float32(yaw), key), door_expert.init(), {}
    for t in range(1, MAX_STEPS + 1):
        action, ex = act(ex, state)
        state = door_step(state, action)
        for name in entry.ENTRY.first_true:
            if name not in first and bool(state.metrics[name]):
                first[name] = t
        if bool(state.done):
            break
    return bool(state.metrics["success"]), t, first


def _expert_policy(expert, num_envs):
    def init(params, first):
        return jax.vmap(lambda _: expert.init())(jnp.arange(num_envs))

    def act(params, carry, state, key):
        action, carry = jax.vmap(expert.__call__)(carry, state)
        return carry, action, whole_body_info(num_envs, interface.BASE_ARM)

    return EvalPolicy(init=init, act=act, observe=no_options)


def test_the_evaluator_times_the_experts_stages(door_env, door_reset_to, door_step, door_expert):
    keys = jax.random.split(jax.random.PRNGKey(5), len(YAWS))
    expected = [
        _reference(door_reset_to, door_step, door_expert, yaw, key)
        for yaw, key in zip(YAWS, keys, strict=True)
    ]
    first = jax.vmap(door_env.reset_to)(jnp.asarray(YAWS, jnp.float32), keys)
    run = jax.jit(
        lambda f: run_episodes(
            door_env,
            _expert_policy(door_expert, len(YAWS)),
            (),
            f,
            jax.random.PRNGKey(0),
            max_steps=MAX_STEPS,
            energy_per_selector=interface.SUBGOAL_SPACE.energy,
            first_true=entry.ENTRY.first_true,
        )
    )
    records = jax.device_get(run(first))
    for i, (success, length, stages) in enumerate(expected):
        assert success and bool(records["success"][i]) and int(records["length"][i]) == length
        for name in entry.ENTRY.first_true:
            assert int(records[f"first/{name}"][i]) == stages[name], (i, name)
    grasp, door_open, goal = (records[f"first/{n}"] for n in entry.ENTRY.first_true)
    assert np.all((grasp > 0) & (grasp < door_open) & (door_open <= goal))
    summary = summarize(records, interface.SUBGOAL_SPACE.selector_names)
    assert summary["success_rate"] == 1.0 and summary["reached/door_open"] == 1.0
    assert summary["time_to/success"] == np.mean([e[1] for e in expected])
    assert summary["energy_saving"] == 0.0 and summary["selector_usage"]["base+arm"] == 1.0
