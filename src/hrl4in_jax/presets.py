"""Named training presets: data, not code paths. Adding one is one entry in `PRESETS`.

`python -m hrl4in_jax.train PRESET [--field value ...]` starts from the preset and applies the
overrides; `python -m hrl4in_jax.train` alone runs `DEFAULT_PRESET`.
"""

from __future__ import annotations

import dataclasses

from hrl4in_jax.config import NetworkConfig, PPOConfig, TrainConfig


@dataclasses.dataclass(frozen=True)
class Preset:
    description: str
    config: TrainConfig


PRESETS: dict[str, Preset] = {
    "toy-quick": Preset(
        "flat PPO on the toy env, small GRU, a few minutes on a laptop CPU",
        TrainConfig(
            algo="ppo",
            network=NetworkConfig(hidden_size=64, gru_size=64),
            ppo=PPOConfig(lr=1e-3, num_minibatches=4),
            num_envs=32,
            num_steps=128,
            total_env_steps=2_000_000,
            chunk_updates=10,
        ),
    ),
    # 32 envs as in the authors' released toy script: 8192 samples per update and 4 whole
    # sequences per minibatch, the paper table's update-per-sample regime.
    "toy-ppo": Preset(
        "flat PPO on the toy env with the paper table's hyperparameters (GRU 512, 32 envs × 256)",
        TrainConfig(
            algo="ppo",
            network=NetworkConfig(hidden_size=256, gru_size=512),
            ppo=PPOConfig(
                lr=1e-4,
                gamma=0.99,
                clip_eps=0.2,
                ent_coef=0.01,
                update_epochs=4,
                num_minibatches=8,
            ),
            num_envs=32,
            num_steps=256,
            total_env_steps=20_000_000,
            chunk_updates=20,
        ),
    ),
}

DEFAULT_PRESET = "toy-quick"
