"""Auto-reset (keeping the final observation) and episode statistics, for any `Env`."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import State, Wrapper


def _select(done: jax.Array, on_done, otherwise):
    """Per-env `where` over matching pytrees; `done` broadcasts over trailing dims."""

    def pick(a, b):
        d = jnp.reshape(done, done.shape + (1,) * (a.ndim - done.ndim))
        return jnp.where(d, a, b)

    return jax.tree.map(pick, on_done, otherwise)


class AutoReset(Wrapper):
    """Resets an env where `terminated | truncated`, keeping the finished step's outcome.

    After a done step the returned state holds the new episode's `env_state` and `obs`, while
    `reward`, `terminated`, `truncated` and `metrics` still describe the step that ended the
    episode, and `info["final_obs"]` holds its (pre-reset) observation.

    Every step resets from `info["key"]` (under vmap both branches are computed anyway) and
    carries on with the key that reset stores, so every env's `reset` must store in `info["key"]`
    a key split from its input, never the input itself. The key chain thus advances by the
    reset's one split per step; a second split here would cost a fifth of the toy env's step.
    """

    def reset(self, key: jax.Array) -> State:
        state = self.env.reset(key)
        info = dict(state.info, final_obs=state.obs)
        return state.replace(info=info)

    def step(self, state: State, action: jax.Array) -> State:
        inner = state.replace(info={k: v for k, v in state.info.items() if k != "final_obs"})
        stepped = self.env.step(inner, action)
        fresh = self.env.reset(stepped.info["key"])
        if fresh.info["key"] is stepped.info["key"]:
            raise ValueError('info["key"]: reset must store a key split from its input, not it')
        done = stepped.done
        env_state = _select(done, fresh.env_state, stepped.env_state)
        obs = _select(done, fresh.obs, stepped.obs)
        info = dict(stepped.info, key=fresh.info["key"], final_obs=stepped.obs)
        return stepped.replace(env_state=env_state, obs=obs, info=info)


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
