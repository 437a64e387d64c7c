"""The door env's registry entry: its constructor, trajectory pose and figures."""

from __future__ import annotations

import jax

from hrl4in_jax.envs.core import Env
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.envs.registry import EnvEntry


def make(config: DoorConfig):
    from hrl4in_jax.envs.door.env import DoorEnv  # MuJoCo is imported here, on use

    return DoorEnv(
        depth_resolution=config.depth_resolution,
        max_steps=config.max_steps,
        stage_bonus=config.stage_bonus,
        reward_weights=config.reward_weights,
        solver_iterations=config.solver_iterations,
        line_search_iterations=config.line_search_iterations,
    )


def pose(env: Env, s) -> dict[str, jax.Array]:
    """The joint positions, the grasp flag and the task phase (what the figures draw)."""
    grasp_eq = env.unwrapped.ids.grasp_eq
    return {"qpos": s.data.qpos, "grasped": s.data.eq_active[..., grasp_eq], "phase": s.phase}


ENTRY = EnvEntry(
    make=make,
    pose=pose,
    cached_reset=True,
    first_true=("grasped", "door_open", "success"),
    figures="hrl4in_jax.envs.door.figures",
    # With jaxlib 0.10's CPU fusion emitters a scan of 10 door steps at batch 4 runs 254
    # env-steps/s (first call 24.4 s); with the older ones 2,046 (16.9 s). The toy's learners run
    # slower with the older ones, hence a per-program option (benchmarks/RESULTS.md, door env step).
    cpu_compiler_options=(("xla_cpu_use_fusion_emitters", False),),
)
