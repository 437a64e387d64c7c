"""Builds what a learner needs from the configs: the wrapped env and the matching network.

Learners see envs only through the core API and the env registry (`envs.registry`). Envs come
wrapped `EpisodeStats(AutoReset(env))`, the auto-reset cached where the registry says so (a
door reset costs about a step); the action head follows the env's action spec
(MultiDiscrete → one categorical per branch, Box → bounded Gaussian).
"""

from __future__ import annotations

import flax.linen as nn
import jax
import numpy as np

from hrl4in_jax.config import EnvConfig, NetworkConfig
from hrl4in_jax.envs import AutoReset, Box, Env, EpisodeStats, MultiDiscrete, registry
from hrl4in_jax.envs.core import ActionSpec, State
from hrl4in_jax.nn.actor_critic import ActorCritic, conv_output_side
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead


def make_env(config: EnvConfig) -> Env:
    """The unbatched env named by `config`, wrapped for learners (auto-reset, episode stats)."""
    entry = registry.entry(config.name)
    return EpisodeStats(AutoReset(entry.make(config.options), cached=entry.cached_reset))


def reset_envs(env: Env, config: EnvConfig, key: jax.Array, num_envs: int) -> State:
    """`num_envs` starts of `env` (batched) from `key`. With `config.stagger_starts` each env's
    step counter starts at a uniform random step in [0, max_steps), so the first episodes end at
    spread-out steps instead of all on one (a learner's envs start together)."""
    states = jax.vmap(env.reset)(jax.random.split(key, num_envs))
    if not config.stagger_starts:
        return states
    inner = states.env_state
    if not hasattr(inner, "step_count"):
        raise ValueError(f"env.stagger_starts: env {config.name!r} has no step counter to stagger")
    count = inner.step_count  # [num_envs]
    offset = jax.random.randint(jax.random.fold_in(key, 1), count.shape, 0, config.max_steps)
    return states.replace(env_state=inner.replace(step_count=count + offset.astype(count.dtype)))


def action_head(spec: ActionSpec, config: NetworkConfig) -> nn.Module:
    """The head whose distribution samples actions of `spec`."""
    if isinstance(spec, MultiDiscrete):
        return MultiDiscreteHead(tuple(int(n) for n in spec.nvec))
    if isinstance(spec, Box):
        low = np.broadcast_to(spec.low, spec.shape).astype(np.float32)
        high = np.broadcast_to(spec.high, spec.shape).astype(np.float32)
        return GaussianHead(
            dim=int(np.prod(spec.shape)),
            mid=tuple(((low + high) / 2).ravel().tolist()),
            half_range=tuple(((high - low) / 2).ravel().tolist()),
            init_std=config.action_std_init,
            min_std=config.action_std_min,
        )
    raise ValueError(f"action_spec: expected MultiDiscrete or Box, got {type(spec).__name__}")


def check_encoder(env: Env, config: NetworkConfig) -> None:
    """Raises a one-line ValueError when a spatial observation is too small for the convs."""
    for name, box in env.observation_spec.items():
        if len(box.shape) != 3:
            continue
        side = conv_output_side(min(box.shape[:2]), config.conv_kernels, config.conv_strides)
        if side < 1:
            raise ValueError(
                f"network.conv_kernels: the {box.shape[0]}×{box.shape[1]} observation "
                f"{name!r} shrinks to nothing under kernels {tuple(config.conv_kernels)} and "
                f"strides {tuple(config.conv_strides)}; use smaller kernels or strides"
            )


def make_network(spec: ActionSpec, config: NetworkConfig) -> ActorCritic:
    """The actor-critic of `config` with the head for `spec`."""
    return actor_critic(action_head(spec, config), config)


def actor_critic(head: nn.Module, config: NetworkConfig) -> ActorCritic:
    """The actor-critic of `config` around any `head` (the flat learner's, an HRL4IN level's)."""
    return ActorCritic(
        head=head,
        hidden_size=config.hidden_size,
        gru_size=config.gru_size,
        conv_features=tuple(config.conv_features),
        conv_kernels=tuple(config.conv_kernels),
        conv_strides=tuple(config.conv_strides),
        gru_unroll=config.gru_unroll,
    )
