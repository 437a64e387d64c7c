"""Builds what a learner needs from the configs: the wrapped env and the matching network.

Learners see envs only through the core API; this is the one place that knows which env a
config names. Envs come wrapped `EpisodeStats(AutoReset(env))`; the action head follows the
env's action spec (MultiDiscrete → one categorical per branch, Box → bounded Gaussian).
"""

from __future__ import annotations

from collections.abc import Callable

import flax.linen as nn
import numpy as np

from hrl4in_jax.config import EnvConfig, NetworkConfig
from hrl4in_jax.envs import AutoReset, Box, Env, EpisodeStats, MultiDiscrete
from hrl4in_jax.envs.core import ActionSpec
from hrl4in_jax.envs.toy import ToyEnv
from hrl4in_jax.envs.toy.nearby import NearbyToyEnv
from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead


def _toy(config: EnvConfig) -> Env:
    options = (config.max_steps, config.global_map, config.shaped_reward)
    if config.start_radius:
        return NearbyToyEnv(config.start_radius, *options)
    return ToyEnv(*options)


ENV_BUILDERS: dict[str, Callable[[EnvConfig], Env]] = {"toy": _toy}


def make_env(config: EnvConfig) -> Env:
    """The unbatched env named by `config`, wrapped for learners (auto-reset, episode stats)."""
    if config.name not in ENV_BUILDERS:
        raise ValueError(
            f"env.name: expected one of {', '.join(ENV_BUILDERS)} (built so far), "
            f"got {config.name!r}"
        )
    return EpisodeStats(AutoReset(ENV_BUILDERS[config.name](config)))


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
