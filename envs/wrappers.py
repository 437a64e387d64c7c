"""Auto-reset (keeping the final observation) and episode statistics, for any `Env`."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import Env, State, Wrapper, select_envs


class AutoReset(Wrapper):
    """Resets an env where `terminated | truncated`, keeping the finished step's outcome.

    After a done step the returned state holds the new episode's `env_state` and `obs`, while
    `reward`, `terminated`, `truncated` and `metrics` still describe the step that ended the
    episode, and `info["final_obs"]` holds its (pre-reset) observation.

    By default every step resets from `info["key"]` (under vmap both branches are computed
    anyway) and carries on with the key that reset stores, so every env's `reset` must store in
    `info["key"]` a key split from its input, never the input itself. The key chain thus advances
    by the reset's one split per step; a second split here would cost a fifth of the toy env's
    step. `refresh` is then the identity.

    With `cached=True`, for envs whose reset costs about a step (the door: kinematics and a
    depth ray cast), a start prepared ahead waits in `info["next_start"]` and a done step swaps
    its `env_state` and `obs` in (a select; no reset in the step). `refresh(state)` prepares a
    fresh one from the key chain; learners call it, vmapped, once per rollout, outside the step
    scan. Between refreshes an env whose episodes end twice restarts both from the same prepared
    start. Wrappers outside this one pass `refresh` through (`Wrapper` delegates it).

    `restart(state, where)` ends episodes on a learner's demand after a step (see there).
    """

    def __init__(self, env: Env, cached: bool = False):
        super().__init__(env)
        self.cached = bool(cached)

    def reset(self, key: jax.Array) -> State:
        state = self.env.reset(key)
        info = dict(state.info, final_obs=state.obs)
        return self.refresh(state.replace(info=info))

    def refresh(self, state: State) -> State:
        """One unbatched env's state with a new prepared start (cached mode), else itself."""
        if not self.cached:
            return state
        start = self._reset_from(state.info["key"])
        info = dict(state.info, key=start.info["key"], next_start=start.replace(info={}))
        return state.replace(info=info)

    def step(self, state: State, action: jax.Array) -> State:
        ours = ("final_obs", "next_start")
        inner = state.replace(info={k: v for k, v in state.info.items() if k not in ours})
        stepped = self.env.step(inner, action)
        if self.cached:
            start, key = state.info["next_start"], stepped.info["key"]
        else:
            start = self._reset_from(stepped.info["key"])
            key = start.info["key"]
        done = stepped.done
        env_state = select_envs(done, start.env_state, stepped.env_state)
        obs = select_envs(done, start.obs, stepped.obs)
        info = dict(stepped.info, key=key, final_obs=stepped.obs)
        if self.cached:
            info["next_start"] = start
        return stepped.replace(env_state=env_state, obs=obs, info=info)

    def restart(self, state: State, where: jax.Array) -> State:
        """One unbatched env's state with its episode ended where `where`, as a truncation: a
        learner's own limit (HAC's cap on top-level attempts) applied after a step. `truncated`
        is set, `info["final_obs"]` keeps the observation the episode ended on, and the
        `env_state` and `obs` become a fresh start: the prepared one (cached mode) or a reset
        from the key chain (which then advances by one split). A state whose step already ended
        its episode (and so restarted) is left as it is."""
        cut = where & ~state.done
        if self.cached:
            start, key = state.info["next_start"], state.info["key"]
        else:
            start = self._reset_from(state.info["key"])
            key = start.info["key"]
        return state.replace(
            env_state=select_envs(cut, start.env_state, state.env_state),
            obs=select_envs(cut, start.obs, state.obs),
            truncated=state.truncated | cut,
            info=dict(state.info, key=key),
        )

    def _reset_from(self, key: jax.Array) -> State:
        fresh = self.env.reset(key)
        if fresh.info["key"] is key:
            raise ValueError('info["key"]: reset must store a key split from its input, not it')
        return fresh


class EpisodeStats(Wrapper):
    """Adds running and finished-episode return, length and success to `metrics`.

    Wrap it around `AutoReset` so it sees each done step: `metrics["episode_done"]` flags them and
    `episode_return`, `episode_length`, `episode_success` hold the finished episode's values there
    (and the last finished episode's elsewhere, so a scan's last step always has a value).
    """

    def reset(self, key: jax.Array) -> State:
        state = self.env.reset(key)
        zero = jnp.zeros_like(state.reward)
        info = dict(state.info, running_return=zero, running_length=zero.astype(jnp.int32))
        metrics = dict(
            state.metrics,
            episode_done=jnp.zeros_like(state.terminated),
            episode_return=zero,
            episode_length=zero.astype(jnp.int32),
            episode_success=jnp.zeros_like(state.terminated),
        )
        return state.replace(info=info, metrics=metrics)

    def step(self, state: State, action: jax.Array) -> State:
        stepped = self.env.step(state, action)
        ret = state.info["running_return"] + stepped.reward
        length = state.info["running_length"] + 1
        done = stepped.done
        success = stepped.metrics.get("success", stepped.terminated)
        metrics = dict(
            stepped.metrics,
            episode_done=done,
            episode_return=jnp.where(done, ret, state.metrics["episode_return"]),
            episode_length=jnp.where(done, length, state.metrics["episode_length"]),
            episode_success=jnp.where(done, success, state.metrics["episode_success"]),
        )
        info = dict(
            stepped.info,
            running_return=jnp.where(done, 0.0, ret),
            running_length=jnp.where(done, 0, length),
        )
        return stepped.replace(metrics=metrics, info=info)

    def restart(self, state: State, where: jax.Array) -> State:
        """The inner `restart` (see `AutoReset.restart`), with the episode it ends recorded as
        finished here: its return, length and success so far."""
        cut = where & ~state.done
        inner = self.env.restart(state, where)
        old = state.metrics
        success = old.get("success", state.terminated)
        metrics = dict(
            inner.metrics,
            episode_done=old["episode_done"] | cut,
            episode_return=jnp.where(cut, state.info["running_return"], old["episode_return"]),
            episode_length=jnp.where(cut, state.info["running_length"], old["episode_length"]),
            episode_success=jnp.where(cut, success, old["episode_success"]),
        )
        info = dict(
            inner.info,
            running_return=jnp.where(cut, 0.0, state.info["running_return"]),
            running_length=jnp.where(cut, 0, state.info["running_length"]),
        )
        return inner.replace(metrics=metrics, info=info)
