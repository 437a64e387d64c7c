"""`DoorEnv`: the interactive door task on the shared env API, stepped with MJX."""

from __future__ import annotations

import copy
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from hrl4in_jax import mjcf
from hrl4in_jax.envs.core import Box, Env, State, SubgoalSpace
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import goals, grasp, interface, kinematics, observations, raycast, rewards
from hrl4in_jax.envs.door.ids import DoorIds
from hrl4in_jax.envs.goal_space import GoalSpace

NUM_ACTIONS = 7  # left wheel, right wheel, 5 arm joints


@struct.dataclass
class DoorState:
    """MJX data plus the task's bookkeeping: step count, phase and its potential."""

    data: mjx.Data
    step_count: jax.Array
    phase: jax.Array
    potential: jax.Array


@struct.dataclass
class SubstepPeaks:
    """What the energy and collision terms read from every physics substep of an env step.

    The largest |normalised speed| of each wheel and arm joint after any substep, and whether
    any substep's contacts counted as a collision, so a step is not judged by its last substep.
    """

    wheel_speed: jax.Array  # [2]
    arm_speed: jax.Array  # [5]
    collided: jax.Array  # bool

    @classmethod
    def none(cls) -> SubstepPeaks:
        """The peaks before the first substep."""
        return cls(
            wheel_speed=jnp.zeros(2, jnp.float32),
            arm_speed=jnp.zeros(len(C.ARM_JOINTS), jnp.float32),
            collided=jnp.zeros((), bool),
        )

    def merge(self, other: SubstepPeaks) -> SubstepPeaks:
        return SubstepPeaks(
            wheel_speed=jnp.maximum(self.wheel_speed, other.wheel_speed),
            arm_speed=jnp.maximum(self.arm_speed, other.arm_speed),
            collided=self.collided | other.collided,
        )


class DoorEnv(Env):
    """Drive to a latched pull door, grasp its handle, pull it open and reach the goal room.

    Actions are 7 normalised velocity commands in [-1, 1] (2 wheels, 5 arm joints), clipped
    inside jit; `validate`/`checked_step` raise instead. One step is 0.1 s: `substeps` physics
    steps of the model's timestep. `depth_resolution` (None = off; default 16) adds a square
    ray-cast depth image `obs["depth"]` (uint8). `stage_bonus` pays +15 whenever the task phase
    advances. `reward_weights` (a `RewardWeights` or a mapping of term name to weight) weighs
    the four reward terms; the paper's by default, and the metrics report each term unweighted.
    `solver_iterations` / `line_search_iterations` override the model's solver settings.
    """

    def __init__(
        self,
        depth_resolution: int | None = C.DEFAULT_DEPTH_RESOLUTION,
        max_steps: int = C.MAX_EPISODE_STEPS,
        stage_bonus: bool = False,
        model: mujoco.MjModel | None = None,
        reward_weights: rewards.RewardWeights | Mapping[str, float] = rewards.PAPER_WEIGHTS,
        solver_iterations: int | None = None,
        line_search_iterations: int | None = None,
    ):
        if depth_resolution is not None and depth_resolution < 1:
            raise ValueError(
                f"depth_resolution: expected None or a positive integer, got {depth_resolution}"
            )
        if max_steps < 1:
            raise ValueError(f"max_steps: expected a positive integer, got {max_steps}")
        self.model = (
            model
            if model is not None
            else mujoco.MjModel.from_xml_path(str(mjcf.path(C.WORLD_XML)))
        )
        if solver_iterations is not None or line_search_iterations is not None:
            self.model = copy.copy(self.model)  # a model passed in stays as it was
            self.model.opt.iterations = solver_iterations or self.model.opt.iterations
            self.model.opt.ls_iterations = line_search_iterations or self.model.opt.ls_iterations
        substeps = C.CONTROL_DT_S / self.model.opt.timestep
        if abs(substeps - round(substeps)) > 1e-6:
            raise ValueError(
                f"model timestep: expected a divisor of {C.CONTROL_DT_S} s, "
                f"got {self.model.opt.timestep}"
            )
        self.substeps = int(round(substeps))
        self.depth_resolution = depth_resolution
        self.max_steps = int(max_steps)
        self.stage_bonus = bool(stage_bonus)
        self.reward_weights = rewards.RewardWeights.of(reward_weights)
        self.ids = DoorIds.resolve(self.model)
        self.mjx_model = mjx.put_model(self.model)
        home = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, home, self.ids.home_key)
        mujoco.mj_forward(self.model, home)
        self._home = mjx.put_data(self.model, home)
        self._arm_max = np.asarray(C.ARM_MAX_RAD_S, np.float32)
        if depth_resolution is not None:
            fovy = float(self.model.cam_fovy[self.ids.camera])
            self._rays = observations.camera_rays(depth_resolution, fovy).astype(np.float32)
            self._scene = raycast.StaticScene.from_model(self.model)

    @property
    def observation_spec(self) -> dict[str, Box]:
        spec = {"state": Box((observations.STATE_SIZE,), jnp.float32, -1.0, 1.0)}
        if self.depth_resolution is not None:
            r = self.depth_resolution
            spec["depth"] = Box((r, r, 1), jnp.uint8, 0, C.DEPTH_LEVELS)
        return spec

    @property
    def action_spec(self) -> Box:
        return Box((NUM_ACTIONS,), jnp.float32, -1.0, 1.0)

    @property
    def subgoal_space(self) -> SubgoalSpace:
        """HRL4IN's subgoal space (the end-effector xyz) and embodiment masks."""
        return interface.SUBGOAL_SPACE

    @property
    def goal_space(self) -> GoalSpace:
        """HAC's goal space: the base's xy as the goal, absolute ee subgoals in the room."""
        return goals.GOAL_SPACE

    def reset(self, key: jax.Array) -> State:
        key, yaw_key = jax.random.split(key)
        yaw = jax.random.uniform(yaw_key, (), minval=-jnp.pi, maxval=jnp.pi)
        return self.reset_to(yaw, key)

    def reset_to(self, yaw: jax.Array, key: jax.Array) -> State:
        """The start state with a given base yaw (rad), e.g. to evaluate over a yaw grid."""
        qpos = self._home.qpos.at[self.ids.base_qpos].set(
            jnp.stack([jnp.float32(C.START_XY[0]), jnp.float32(C.START_XY[1]), yaw])
        )
        # kinematics only: the home state is at rest, so forces stay the keyframe's zeros
        d = mjx.camlight(
            self.mjx_model, mjx.kinematics(self.mjx_model, self._home.replace(qpos=qpos))
        )
        grasped = d.eq_active[self.ids.grasp_eq]
        door_angle = d.qpos[self.ids.door_qpos]
        phase = rewards.phase(door_angle, grasped)
        env_state = DoorState(
            data=d,
            step_count=jnp.zeros((), jnp.int32),
            phase=phase,
            potential=self._potential(d, phase),
        )
        zero = jnp.zeros((), jnp.float32)
        false = jnp.zeros((), bool)
        terms = {name: zero for name in ("success", "progress", "energy", "collision", "stage")}
        return State(
            env_state=env_state,
            obs=self._observe(d, false, grasped),
            reward=zero,
            terminated=false,
            truncated=false,
            metrics=self._metrics(terms, d, false, grasped, false),
            info={"key": key},
        )

    def step(self, state: State, action: jax.Array) -> State:
        return self.finish_step(state, *self.physics(state, action))

    def physics(self, state: State, action: jax.Array) -> tuple[mjx.Data, SubstepPeaks]:
        """The env step's `substeps` MJX steps, and the speed and contact peaks over them."""
        action = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        wheel_cmd = action[:2] * C.WHEEL_MAX_RAD_S
        arm_cmd = action[2:] * self._arm_max

        def substep(_, carry):
            d, peaks = carry
            base = kinematics.servo_targets(wheel_cmd, d.qpos[self.ids.base_qpos[2]])
            ctrl = d.ctrl.at[self.ids.base_act].set(base).at[self.ids.arm_act].set(arm_cmd)
            d = mjx.step(self.mjx_model, d.replace(ctrl=ctrl))
            return d, peaks.merge(self._substep_peaks(d))

        start = (state.env_state.data, SubstepPeaks.none())
        return jax.lax.fori_loop(0, self.substeps, substep, start)

    def _substep_peaks(self, d: mjx.Data) -> SubstepPeaks:
        """One substep's |normalised joint speeds| after it and whether its contacts (found at
        its start pose) count as a collision; the grasp flag is constant within an env step."""
        yaw = d.qpos[self.ids.base_qpos[2]]
        wheel = kinematics.wheel_speeds(d.qvel[self.ids.base_qvel], yaw) / C.WHEEL_MAX_RAD_S
        contact = d._impl.contact
        collided = rewards.collision(
            contact.dist, self._is_grasp_contact(contact.geom), d.eq_active[self.ids.grasp_eq]
        )
        return SubstepPeaks(
            wheel_speed=jnp.abs(wheel),
            arm_speed=jnp.abs(d.qvel[self.ids.arm_qvel] / self._arm_max),
            collided=collided,
        )

    def finish_step(self, state: State, stepped: mjx.Data, peaks: SubstepPeaks) -> State:
        """Everything after the physics: blow-up guard, grasp and latch, reward, obs, flags."""
        s = state.env_state
        finite = jnp.all(jnp.isfinite(stepped.qpos)) & jnp.all(jnp.isfinite(stepped.qvel))
        d = jax.tree.map(lambda new, old: jnp.where(finite, new, old), stepped, s.data)

        ee = d.site_xpos[self.ids.ee_site]
        handle = d.site_xpos[self.ids.handle_site]
        door_angle = d.qpos[self.ids.door_qpos]
        collided = peaks.collided & finite
        d = d.replace(eq_active=grasp.update(self.ids, d.eq_active, ee, handle, door_angle))
        grasped = d.eq_active[self.ids.grasp_eq]

        phase = rewards.phase(door_angle, grasped, s.phase)
        potential = self._potential(d, phase)
        terms = rewards.reward_terms(
            base_xy=d.qpos[self.ids.base_qpos[:2]],
            wheel_speed_norm=peaks.wheel_speed,
            arm_speed_norm=peaks.arm_speed,
            collided=collided,
            phase_id=phase,
            prev_phase_id=s.phase,
            potential_now=potential,
            prev_potential=s.potential,
            stage_bonus=self.stage_bonus,
        )
        terms = jax.tree.map(lambda x: jnp.where(finite, x, 0.0), terms)
        tipped = jnp.any(
            jnp.abs(observations.base_rpy(d.xmat[self.ids.base_body])[:2]) > C.TIP_OVER_RAD
        )
        success = terms["success"] > 0.0
        terminated = success | tipped | ~finite
        step_count = s.step_count + 1
        truncated = ~terminated & (step_count >= self.max_steps)
        env_state = DoorState(data=d, step_count=step_count, phase=phase, potential=potential)
        return state.replace(
            env_state=env_state,
            obs=self._observe(d, collided, grasped),
            reward=rewards.total(terms, self.reward_weights),
            terminated=terminated,
            truncated=truncated,
            metrics=self._metrics(terms, d, collided, grasped, ~finite),
        )

    def _is_grasp_contact(self, geom: jax.Array) -> jax.Array:
        """Which contacts `[ncon, 2]` are between a grasping arm geom and the door panel."""
        arm = jnp.isin(geom, self.ids.grasp_geoms)
        door = geom == self.ids.door_geom
        return (arm[:, 0] & door[:, 1]) | (arm[:, 1] & door[:, 0])

    def _potential(self, d: mjx.Data, phase: jax.Array) -> jax.Array:
        return rewards.potential(
            phase,
            d.site_xpos[self.ids.ee_site],
            d.site_xpos[self.ids.handle_site],
            d.qpos[self.ids.door_qpos],
            d.qpos[self.ids.base_qpos[:2]],
        )

    def _observe(self, d: mjx.Data, collided, grasped) -> dict[str, jax.Array]:
        obs = {"state": observations.state_vector(self.ids, d, collided, grasped)}
        if self.depth_resolution is not None:
            obs["depth"] = observations.depth_image(
                self._scene, d, self.ids, self._rays, self.depth_resolution
            )
        return obs

    def _metrics(self, terms, d, collided, grasped, nonfinite) -> dict[str, jax.Array]:
        metrics = {f"reward_{name}": value for name, value in terms.items()}
        metrics.update(
            success=terms["success"] > 0.0,
            collision=collided,
            grasped=grasped,
            door_angle=d.qpos[self.ids.door_qpos],
            door_open=d.qpos[self.ids.door_qpos] > C.DOOR_OPEN_RAD,
            energy=terms["energy"],
            physics_nonfinite=nonfinite,
        )
        return metrics
