"""The batch evaluator on the door env, driven by the scripted expert: its episodes, successes
and stage times equal the expert's own step-by-step loop (the reference of the expert's test).

The comparison runs in a child process (a background job, `tests/background.py`): its two
compiles of the MJX step would otherwise hold up the in-process tests."""

import json
import sys

import background
import numpy as np

from hrl4in_jax.envs.door import entry

_COMPARE = """
import json
import jax, jax.numpy as jnp, numpy as np
from hrl4in_jax.envs.door import DoorEnv, ScriptedExpert, entry, interface
from hrl4in_jax.eval import EvalPolicy, run_episodes, summarize
from hrl4in_jax.learners.api import whole_body_info
from hrl4in_jax.rl.agent import no_options

YAWS, MAX_STEPS, STAGES = (0.3, -2.2), 400, entry.ENTRY.first_true
env = DoorEnv(depth_resolution=None)
expert = ScriptedExpert(env)
keys = jax.random.split(jax.random.PRNGKey(5), len(YAWS))

# the reference: each episode as a Python loop over the jitted, unbatched step
reset_to, step, act = jax.jit(env.reset_to), jax.jit(env.step), jax.jit(expert.__call__)
reference = []
for yaw, key in zip(YAWS, keys):
    state, ex, first = reset_to(jnp.float32(yaw), key), expert.init(), {}
    for t in range(1, MAX_STEPS + 1):
        action, ex = act(ex, state)
        state = step(state, action)
        for name in STAGES:
            if name not in first and bool(state.metrics[name]):
                first[name] = t
        if bool(state.done):
            break
    reference.append({"success": bool(state.metrics["success"]), "length": t, "first": first})

def policy_act(params, carry, state, key):
    action, carry = jax.vmap(expert.__call__)(carry, state)
    return carry, action, whole_body_info(len(YAWS), interface.BASE_ARM)

policy = EvalPolicy(
    init=lambda params, first: jax.vmap(lambda _: expert.init())(jnp.arange(len(YAWS))),
    act=policy_act,
    observe=no_options,
)
first = jax.vmap(env.reset_to)(jnp.asarray(YAWS, jnp.float32), keys)
run = jax.jit(lambda f: run_episodes(
    env, policy, (), f, jax.random.PRNGKey(0), max_steps=MAX_STEPS,
    energy_per_selector=interface.SUBGOAL_SPACE.energy, first_true=STAGES,
))
records = jax.device_get(run(first))
summary = summarize(records, interface.SUBGOAL_SPACE.selector_names, stages=STAGES)
plain = {k: np.asarray(v).tolist() for k, v in records.items()}
print(json.dumps({"reference": reference, "records": plain, "summary": summary}))
"""


@background.job
def expert_evaluation(folder):
    """The expert's episodes through its own loop and through the evaluator, in a child."""
    done = background.run([sys.executable, "-c", _COMPARE], 600, env=background.package_flags_env())
    if done.returncode:
        raise AssertionError(done.stderr[-3000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_evaluator_times_the_experts_stages():
    out = expert_evaluation.result()
    records, reference, summary = out["records"], out["reference"], out["summary"]
    for i, expected in enumerate(reference):
        assert expected["success"] and records["success"][i]
        assert records["length"][i] == expected["length"]
        for name in entry.ENTRY.first_true:
            assert records[f"first/{name}"][i] == expected["first"][name], (i, name)
    grasp, door_open, goal = (np.asarray(records[f"first/{n}"]) for n in entry.ENTRY.first_true)
    assert np.all((grasp > 0) & (grasp < door_open) & (door_open <= goal))
    assert summary["success_rate"] == 1.0 and summary["reached/door_open"] == 1.0
    assert summary["time_to/success"] == np.mean([e["length"] for e in reference])
    assert summary["energy_saving"] == 0.0 and summary["selector_usage"]["base+arm"] == 1.0
