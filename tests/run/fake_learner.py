"""A tiny learner for run-layer tests: noisy Adam steps towards a target, with RNG and counter.

Its train state has the parts a real one has (params, optax state, raw key, update counter, an
"env" buffer), and every update draws from the key, so resuming exactly is genuinely tested.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from hrl4in_jax.config import PPOConfig, TrainConfig
from hrl4in_jax.learners.api import Learner

TARGET = jnp.array([1.0, -2.0, 0.5, 3.0])


def tiny_config(num_updates: int, **overrides) -> TrainConfig:
    """8 env steps per update, so `total_env_steps = 8 × num_updates`."""
    fields = dict(
        num_envs=2,
        num_steps=4,
        total_env_steps=8 * num_updates,
        chunk_updates=3,
        ppo=PPOConfig(num_minibatches=1),
    )
    fields.update(overrides)
    return TrainConfig(**fields)


def make_fake_learner(nan_at_update: int | None = None, lr: float = 0.05) -> Learner:
    """`nan_at_update`: the update (1-based) whose params turn NaN, to test the guard."""
    optimizer = optax.adam(lr)

    def init(key):
        key, sub = jax.random.split(key)
        params = jax.random.normal(sub, TARGET.shape)
        return {
            "params": params,
            "opt": optimizer.init(params),
            "key": key,
            "update": jnp.int32(0),
            "env": jnp.zeros((2, 3)),
        }

    def update(state):
        key, noise_key = jax.random.split(state["key"])
        noise = jax.random.normal(noise_key, TARGET.shape)
        grads = state["params"] - TARGET + 0.3 * noise
        updates, opt = optimizer.update(grads, state["opt"], state["params"])
        params = optax.apply_updates(state["params"], updates)
        step = state["update"] + 1
        if nan_at_update is not None:
            params = jnp.where(step == nan_at_update, jnp.nan, params)
        error = jnp.abs(params - TARGET)
        new = {
            "params": params,
            "opt": opt,
            "key": key,
            "update": step,
            "env": state["env"] + noise[:3],
        }
        metrics = {
            "env_steps": step * 8,
            "episodes": (step % 2).astype(jnp.float32) * 2.0,
            "episode_return": -jnp.sum(error),
            "episode_length": jnp.float32(10.0),
            "success": jnp.mean((error < 0.5).astype(jnp.float32)),
            "loss/total": jnp.sum(grads**2),
            "nonfinite": jnp.int32(0),
        }
        return new, metrics

    return Learner(init=init, update=update)
