"""The Interactive ToyEnv on the shared env API (`reset`, `step`, specs)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import Box, Env, MultiDiscrete, State, SubgoalSpace
from hrl4in_jax.envs.toy import layout, rules, starts, subgoals
from hrl4in_jax.envs.toy.config import check_shaping
from hrl4in_jax.envs.toy.rules import ToyState

ACTION_NVEC = (4, 3)  # (base, arm)
MAX_STEPS = 500


class ToyEnv(Env):
    """The paper's 11×11 two-room grid with a sliding door, exactly as the authors released it.

    Inside jit, out-of-range action components are clipped to their range; `checked_step`
    (or `validate`) raises instead. `global_map=True` adds the paper's 11×11×4 map observation.

    Two potential-based shapings, both off by default (the authors' is off in their released
    config, `sparse_reward: true`); φ is `rules.potential`, the cells and door states still to
    go along agent→door→target:
    - `shaped_reward=True`, the authors' form: (φ_prev − φ_new) / φ0 per step, φ0 the episode's
      start potential (the env state is then a `ShapedToyState`); 1 in all over a successful
      episode;
    - `shaping_per_cell=c > 0`, ours: c per cell or door state of progress, c·(φ_prev − φ_new).
    """

    def __init__(
        self,
        max_steps: int = MAX_STEPS,
        global_map: bool = False,
        shaped_reward: bool = False,
        shaping_per_cell: float = 0.0,
    ):
        if max_steps < 1:
            raise ValueError(f"max_steps: expected a positive integer, got {max_steps}")
        check_shaping(shaped_reward, shaping_per_cell)
        self.max_steps = int(max_steps)
        self.global_map = bool(global_map)
        self.shaped_reward = bool(shaped_reward)
        self.shaping_per_cell = float(shaping_per_cell)

    @property
    def observation_spec(self) -> dict[str, Box]:
        spec = {
            "sensor": Box((4,), jnp.float32, -1.0, 1.0),
            "auxiliary_sensor": Box((9,), jnp.float32, -1.0, 1.0),
        }
        if self.global_map:
            spec["global_map"] = Box((layout.SIZE, layout.SIZE, 4), jnp.float32, 0.0, 1.0)
        return spec

    @property
    def action_spec(self) -> MultiDiscrete:
        return MultiDiscrete(ACTION_NVEC)

    @property
    def subgoal_space(self) -> SubgoalSpace:
        """HRL4IN's subgoal space (the normalised sensor) and embodiment masks."""
        return subgoals.SUBGOAL_SPACE

    def observe(self, s: ToyState) -> dict[str, jax.Array]:
        obs = {"sensor": rules.sensor(s), "auxiliary_sensor": rules.auxiliary_sensor(s)}
        if self.global_map:
            obs["global_map"] = rules.global_map(s)
        return obs

    def reset(self, key: jax.Array) -> State:
        key, start_key = jax.random.split(key)
        return self.reset_to(starts.sample_start(start_key), key)

    def reset_to(self, start: ToyState, key: jax.Array) -> State:
        """A state at a given start (see `starts.make_state`), e.g. for evaluation over all."""
        zero = jnp.zeros((), jnp.float32)
        false = jnp.zeros((), bool)
        if self.shaped_reward:
            start = rules.with_start_potential(start)
        return State(
            env_state=start,
            obs=self.observe(start),
            reward=zero,
            terminated=false,
            truncated=false,
            metrics={"success": false, "energy": jnp.zeros((), jnp.int32)},
            info={"key": key},
        )

    def step(self, state: State, action: jax.Array) -> State:
        s = rules.transition(state.env_state, action)
        success = rules.at_target(s)
        truncated = ~success & (s.step_count >= self.max_steps)
        reward = rules.reward(s, action)
        if self.shaped_reward:
            reward = reward + rules.start_relative_progress(state.env_state, s)
        if self.shaping_per_cell:
            reward = reward + self.shaping_per_cell * rules.progress(state.env_state, s)
        return state.replace(
            env_state=s,
            obs=self.observe(s),
            reward=reward,
            terminated=success,
            truncated=truncated,
            metrics={"success": success, "energy": rules.energy(action)},
        )
