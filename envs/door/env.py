"""`DoorEnv`: the interactive door task on the shared env API, stepped with MJX."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from hrl4in_jax import mjcf
from hrl4in_jax.envs.core import Box, Env, State
from hrl4in_jax.envs.door import constants as C
from hrl4in_jax.envs.door import grasp, kinematics, observations, raycast, rewards
from hrl4in_jax.envs.door.ids import DoorIds

NUM_ACTIONS = 7  # left wheel, right wheel, 5 arm joints


@struct.dataclass
class DoorState:
    """MJX data plus the task's bookkeeping: step count, phase and its potential."""

    data: mjx.Data
    step_count: jax.Array
    phase: jax.Array
    potential: jax.Array


class DoorEnv(Env):
    """Drive to a latched pull door, grasp its handle, pull it open and reach the goal room.

    Actions are 7 normalised velocity commands in [-1, 1] (2 wheels, 5 arm joints), clipped
    inside jit; `validate`/`checked_step` raise instead. One step is 0.1 s: `substeps` physics
    steps of the model's timestep. `depth_resolution` (None = off; default 16) adds a square
    ray-cast depth image `obs["depth"]`. `stage_bonus` pays +15 whenever the task phase advances.
    """

    def __init__(
        self,
        depth_resolution: int | None = C.DEFAULT_DEPTH_RESOLUTION,
        max_steps: int = C.MAX_EPISODE_STEPS,
        stage_bonus: bool = False,
        model: mujoco.MjModel | None = None,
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
            spec["depth"] = Box((r, r, 1), jnp.float32, 0.0, 1.0)
        return spec

    @property
    def action_spec(self) -> Box:
        return Box((NUM_ACTIONS,), jnp.float32, -1.0, 1.0)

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
        s = state.env_state
        action = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        wheel_cmd = action[:2] * C.WHEEL_MAX_RAD_S
        arm_cmd = action[2:] * self._arm_max

        def substep(_, d):
            base = kinematics.servo_targets(wheel_cmd, d.qpos[self.ids.base_qpos[2]])
            ctrl = d.ctrl.at[self.ids.base_act].set(base).at[self.ids.arm_act].set(arm_cmd)
            return mjx.step(self.mjx_model, d.replace(ctrl=ctrl))

        stepped = jax.lax.fori_loop(0, self.substeps, substep, s.data)
        return self.finish_step(state, stepped)

    def finish_step(self, state: State, stepped: mjx.Data) -> State:
        """Everything after the physics: blow-up guard, grasp and latch, reward, obs, flags."""
        s = state.env_state
        finite = jnp.all(jnp.isfinite(stepped.qpos)) & jnp.all(jnp.isfinite(stepped.qvel))
        d = jax.tree.map(lambda new, old: jnp.where(finite, new, old), stepped, s.data)

        ee = d.site_xpos[self.ids.ee_site]
        handle = d.site_xpos[self.ids.handle_site]
        door_angle = d.qpos[self.ids.door_qpos]
        grasped_now = d.eq_active[self.ids.grasp_eq]
        contact = d._impl.contact
        is_grasp_contact = self._is_grasp_contact(contact.geom)
        collided = rewards.collision(contact.dist, is_grasp_contact, grasped_now)
        d = d.replace(eq_active=grasp.update(self.ids, d.eq_active, ee, handle, door_angle))
        grasped = d.eq_active[self.ids.grasp_eq]

        phase = rewards.phase(door_angle, grasped, s.phase)
        potential = self._potential(d, phase)
        base_xy = d.qpos[self.ids.base_qpos[:2]]
        yaw = d.qpos[self.ids.base_qpos[2]]
        terms = rewards.reward_terms(
            base_xy=base_xy,
            wheel_speed_norm=kinematics.wheel_speeds(d.qvel[self.ids.base_qvel], yaw)
            / C.WHEEL_MAX_RAD_S,
            arm_speed_norm=d.qvel[self.ids.arm_qvel] / self._arm_max,
            contact_dist=contact.dist,
            is_grasp_contact=is_grasp_contact,
            grasped=grasped_now,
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
            reward=rewards.total(terms),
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
            energy=terms["energy"],
            physics_nonfinite=nonfinite,
        )
        return metrics
