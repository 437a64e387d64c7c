"""Door env throughput (env steps/s vs batch, with and without depth) and substep stability.

Each env step is 0.1 s of world time (all physics substeps). Prints one JSON line per
measurement. Throughput: `jit(vmap(step))` inside a `lax.scan` of `--steps` steps with random
commands; compile_s is the first call (trace + compile + one run). The programs compile with the
door's per-program XLA options, as the package's do (`hrl4in_jax.envs.registry.compiler_options`:
on the CPU with jaxlib 0.10, XLA's older fusion emitters), or with `--xla-defaults` without them,
each line naming them. `--ablations` profiles the
physics without depth: the same throughput with the model's solver iterations halved, contact
dimension 1 (all pairs, or the arm's), the arm's 21 capsule contact pairs removed, contacts off,
or every constraint off (what each part of the step costs), each line with the model's contact
slots and constraint rows and XLA's FLOP and byte count of one `mjx.step` (a while loop's body,
e.g. one solver iteration, counts once).
Stability (`--stability`, CPU MuJoCo): drift of the base and end-effector after 4 s of the same
commands with 4, 5, 10 substeps against a 20-substep (0.005 s) reference. Convergence
(`--convergence`, CPU MuJoCo in float64): how many solver iterations each substep with
constraint rows needs along the scripted expert's episodes, the cap raised to 6.

    python benchmarks/door_env.py --batches 1 2 4 --depths 0 16 --steps 20
    python benchmarks/door_env.py --batches 1024 4096 16384 65536 --depths 0 16 32 64
    python benchmarks/door_env.py --batches 16384 --ablations
    python benchmarks/door_env.py --batches 16384 --ablations "as built" "contacts off"
    python benchmarks/door_env.py --stability
    JAX_PLATFORMS=cpu python benchmarks/door_env.py --convergence
    JAX_PLATFORMS=cpu python benchmarks/door_env.py --batches 4 --steps 10 [--xla-defaults]
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import mujoco
import numpy as np
from mujoco import mjx

from hrl4in_jax import mjcf, xla_flags
from hrl4in_jax.envs import registry
from hrl4in_jax.envs.door import DoorEnv
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door.expert import ScriptedExpert


def _emit(**record) -> None:
    print(json.dumps(record), flush=True)


def _load_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))


# the arm's collision capsules, geom1 of each arm pair
ARM_PAIR_GEOMS = ("upper_arm", "forearm", "hand_collision")


def _without_arm_pairs() -> mujoco.MjModel:
    """The model with only the base's contact pairs (sphere-box): the capsule pairs' cost."""
    spec = mujoco.MjSpec.from_file(str(mjcf.path(C.WORLD_XML)))
    for pair in list(spec.pairs):
        if pair.geomname1 in ARM_PAIR_GEOMS:
            spec.delete(pair)
    return spec.compile()


def _changed(change):
    """A model factory: the as-built model with `change` applied in place."""

    def make() -> mujoco.MjModel:
        m = _load_model()
        change(m)
        return m

    return make


def _halve_solver(m: mujoco.MjModel) -> None:
    m.opt.iterations, m.opt.ls_iterations = m.opt.iterations // 2, m.opt.ls_iterations // 2


def _solver(iterations: int, ls_iterations: int):
    def apply(m: mujoco.MjModel) -> None:
        m.opt.iterations, m.opt.ls_iterations = iterations, ls_iterations

    return apply


def _condim_1(m: mujoco.MjModel) -> None:
    m.pair_dim[:] = 1


def _arm_condim_1(m: mujoco.MjModel) -> None:
    """Frictionless arm contacts (1 row each instead of 4); the base's pairs keep condim 3."""
    arm = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) for name in ARM_PAIR_GEOMS]
    on_arm = np.isin(m.pair_geom1, arm) | np.isin(m.pair_geom2, arm)
    m.pair_dim[:] = np.where(on_arm, 1, m.pair_dim)


def _disable(flag: int):
    def apply(m: mujoco.MjModel) -> None:
        m.opt.disableflags |= flag

    return apply


# Name -> a model factory: the physics profile of `--ablations`.
ABLATIONS = {
    "as built": _load_model,
    "solver iterations halved": _changed(_halve_solver),
    "solver iterations 4 / 8": _changed(_solver(4, 8)),
    "solver iterations 3 / 8": _changed(_solver(3, 8)),
    "contact pairs condim 1": _changed(_condim_1),
    "arm contact pairs condim 1": _changed(_arm_condim_1),
    "arm contact pairs removed": _without_arm_pairs,
    "contacts off": _changed(_disable(mujoco.mjtDisableBit.mjDSBL_CONTACT)),
    "constraints off": _changed(_disable(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)),
}


def constraint_shape(model: mujoco.MjModel) -> dict:
    """MJX's fixed contact slots and constraint rows for `model` (the solver's problem size)."""
    dx = mjx.make_data(mjx.put_model(model))
    return {"contact_slots": int(dx._impl.ncon), "constraint_rows": int(dx._impl.nefc)}


def physics_cost(model: mujoco.MjModel) -> dict:
    """`constraint_shape` and XLA's FLOP and byte count of one `mjx.step` of `model`."""
    mx = mjx.put_model(model)
    cost = jax.jit(mjx.step).lower(mx, mjx.make_data(mx)).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return {
        **constraint_shape(model),
        "mjx_step_kflop": round(float(cost["flops"]) / 1e3, 1),
        "mjx_step_kbytes": round(float(cost["bytes accessed"]) / 1e3, 1),
    }


def throughput(
    batch: int,
    depth: int,
    steps: int,
    repeats: int,
    model: mujoco.MjModel | None = None,
    options: dict | None = None,
) -> dict:
    """`options`: XLA's per-program options (the package's: `registry.compiler_options`)."""
    env = DoorEnv(depth_resolution=depth or None, model=model)
    step = jax.vmap(env.step)

    def rollout(states, key):
        def body(carry, k):
            actions = jax.random.uniform(k, (batch, 7), minval=-1.0, maxval=1.0)
            return step(carry, actions), None

        states, _ = jax.lax.scan(body, states, jax.random.split(key, steps))
        return states

    rollout = jax.jit(rollout, compiler_options=options)
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    states = jax.block_until_ready(jax.jit(jax.vmap(env.reset), compiler_options=options)(keys))
    start = time.perf_counter()
    states = jax.block_until_ready(rollout(states, jax.random.PRNGKey(1)))
    compile_s = time.perf_counter() - start
    best = float("inf")
    for r in range(repeats):
        start = time.perf_counter()
        states = jax.block_until_ready(rollout(states, jax.random.PRNGKey(2 + r)))
        best = min(best, time.perf_counter() - start)
    return {
        "device": str(jax.devices()[0].device_kind),
        "jax_version": jax.__version__,
        "batch": batch,
        "depth": depth,
        "steps": steps,
        "substeps": env.substeps,
        "steps_per_s": batch * steps / best,
        "physics_steps_per_s": batch * steps * env.substeps / best,
        "compile_s": compile_s,
        "compiler_options": options,
    }


def _set_controls(data: mujoco.MjData, action: np.ndarray, ids) -> None:
    """The env's command mapping in numpy: differential drive on the base, arm joint rates."""
    wheel = action[:2] * C.WHEEL_MAX_RAD_S
    forward = C.WHEEL_RADIUS_M * (wheel[0] + wheel[1]) / 2.0
    yaw_rate = C.WHEEL_RADIUS_M * (wheel[1] - wheel[0]) / C.AXLE_TRACK_M
    yaw = data.qpos[ids.base_qpos[2]]
    data.ctrl[ids.base_act] = [forward * np.cos(yaw), forward * np.sin(yaw), yaw_rate]
    data.ctrl[ids.arm_act] = action[2:] * np.asarray(C.ARM_MAX_RAD_S)


def stability(seconds: float = 4.0) -> list[dict]:
    """Base and EE drift vs a 0.005 s reference under the same commands (CPU MuJoCo)."""
    env = DoorEnv(depth_resolution=None)
    ids = env.ids
    n_steps = int(round(seconds / C.CONTROL_DT_S))
    t = np.arange(n_steps)[:, None] * C.CONTROL_DT_S
    actions = 0.6 * np.sin(0.8 * t + np.arange(7)[None, :])

    def run(substeps: int):
        model = _load_model()
        model.opt.timestep = C.CONTROL_DT_S / substeps
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, ids.home_key)
        start = time.perf_counter()
        for action in actions:
            for _ in range(substeps):
                _set_controls(data, action, ids)
                mujoco.mj_step(model, data)
        wall = time.perf_counter() - start
        return data.qpos[ids.base_qpos[:2]].copy(), data.site_xpos[ids.ee_site].copy(), wall

    ref_base, ref_ee, _ = run(20)
    records = []
    for substeps in (4, 5, 10):
        base, ee, wall = run(substeps)
        records.append(
            {
                "mode": "stability",
                "substeps": substeps,
                "timestep_s": C.CONTROL_DT_S / substeps,
                "seconds": seconds,
                "base_drift_m": float(np.linalg.norm(base - ref_base)),
                "ee_drift_m": float(np.linalg.norm(ee - ref_ee)),
                "cpu_env_steps_per_s": n_steps / wall,
            }
        )
    return records


def convergence(num_yaws: int = 4, cap: int = 6, max_steps: int = 400) -> dict:
    """Share of the substeps with constraint rows that CPU MuJoCo's solver ends within k
    iterations, from MJX states along the scripted expert's episodes (num_yaws start yaws)."""
    env = DoorEnv(depth_resolution=None, solver_iterations=cap)
    expert = ScriptedExpert(env)
    act, step = registry.jit("door", expert.__call__), registry.jit("door", env.step)
    reset_to = registry.jit("door", env.reset_to)
    ids, iterations, successes = env.ids, [], []
    for i, yaw in enumerate(np.linspace(-np.pi, np.pi, num_yaws, endpoint=False)):
        state, plan = reset_to(np.float32(yaw), jax.random.PRNGKey(i)), expert.init()
        for _ in range(max_steps):
            action, plan = act(plan, state)
            data = mjx.get_data(env.model, state.env_state.data)
            for _ in range(env.substeps):
                _set_controls(data, np.asarray(action), ids)
                mujoco.mj_step(env.model, data)
                if data.nefc:
                    iterations.append(int(data.solver_niter[0]))
            state = step(state, action)
            if bool(state.done):
                break
        successes.append(bool(state.metrics["success"]))
    counts = np.asarray(iterations)
    return {
        "mode": "convergence",
        "episodes": num_yaws,
        "expert_successes": int(sum(successes)),
        "substeps_with_rows": len(counts),
        "share_within": {k: float(np.mean(counts <= k)) for k in range(cap + 1)},
    }


def main() -> None:
    xla_flags.apply()  # before anything starts a jax backend
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--depths", type=int, nargs="+", default=[0], help="0 = no depth")
    parser.add_argument("--steps", type=int, default=20, help="env steps per timed scan")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--stability", action="store_true")
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument(
        "--ablations",
        nargs="*",
        choices=list(ABLATIONS),
        help="physics profile, no depth: the named ablations, or all of them when none is named",
    )
    parser.add_argument(
        "--xla-defaults",
        action="store_true",
        help="compile with XLA's defaults, not the door's per-program options (CPU, jaxlib 0.10)",
    )
    args = parser.parse_args()
    options = None if args.xla_defaults else registry.compiler_options("door")
    if args.stability:
        for record in stability():
            _emit(**record)
        return
    if args.convergence:
        _emit(**convergence())
        return
    if args.ablations is not None:
        for name in args.ablations or ABLATIONS:
            model = ABLATIONS[name]()
            cost = physics_cost(model)
            for batch in args.batches:
                record = throughput(batch, 0, args.steps, args.repeats, model, options)
                _emit(ablation=name, **cost, **record)
        return
    for depth in args.depths:
        for batch in args.batches:
            _emit(**throughput(batch, depth, args.steps, args.repeats, options=options))


if __name__ == "__main__":
    main()
