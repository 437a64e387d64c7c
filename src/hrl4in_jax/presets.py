"""Named training presets: data, not code paths. Adding one is one entry in `TOY_PRESETS`,
`DOOR_PRESETS` or `POINT_PRESETS` (together `PRESETS`).

`python -m hrl4in_jax.train PRESET [--field value ...]` starts from the preset and applies the
overrides; `python -m hrl4in_jax.train` alone runs `DEFAULT_PRESET`.
"""

from __future__ import annotations

import dataclasses

from hrl4in_jax.config import (
    EnvConfig,
    HACConfig,
    HRLConfig,
    NetworkConfig,
    PPOConfig,
    TrainConfig,
)
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.envs.toy.config import ToyConfig


@dataclasses.dataclass(frozen=True)
class Preset:
    description: str
    config: TrainConfig


def _with_batch(config: TrainConfig, num_envs: int, num_minibatches: int, **fields) -> TrainConfig:
    """`config` with another env count and minibatch count (both levels), and other fields."""
    minibatches = dict(num_minibatches=num_minibatches)
    hl = dataclasses.replace(config.hrl.hl, **minibatches)
    return dataclasses.replace(
        config,
        num_envs=num_envs,
        ppo=dataclasses.replace(config.ppo, **minibatches),
        hrl=dataclasses.replace(config.hrl, hl=hl),
        **fields,
    )


_HRL4IN_QUICK = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(timeout_terminal=True, toy=ToyConfig(shaping_per_cell=0.1)),
    network=NetworkConfig(hidden_size=64, gru_size=64),
    ppo=PPOConfig(lr=1e-3, clip_eps=0.1, anneal_clip=True, ent_coef=0.03, num_minibatches=4),
    hrl=HRLConfig(
        hl=PPOConfig(lr=3e-4, gamma=0.99, clip_eps=0.1, ent_coef=0.03, num_minibatches=4),
        hl_return="smdp",
    ),
    num_envs=32,
    num_steps=128,
    total_env_steps=4_096_000,
    chunk_updates=20,
)
"""The learner of the CLI default (toy-hrl4in-quick, commented there), shared by toy-hrl4in-gpu."""

_HRL4IN_GPU = _with_batch(
    _HRL4IN_QUICK,
    num_envs=64,
    num_minibatches=8,
    total_env_steps=16_384_000,  # 2000 updates
    chunk_updates=50,
)
"""toy-hrl4in-gpu (commented there), the base of toy-hrl4in-decay."""


TOY_PRESETS: dict[str, Preset] = {
    "toy-quick": Preset(
        "flat PPO on the toy env, small GRU, a few minutes on a laptop CPU",
        TrainConfig(
            algo="ppo",
            network=NetworkConfig(hidden_size=64, gru_size=64),
            ppo=PPOConfig(lr=1e-3, num_minibatches=4),
            num_envs=32,
            num_steps=128,
            total_env_steps=2_048_000,  # 500 updates: whole chunks, so one compile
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
            total_env_steps=20_480_000,  # 2500 updates
            chunk_updates=20,
        ),
    ),
    # The authors' released toy script, its 32 envs × 1024 steps reshaped to 256 × 128 (the same
    # 32768 samples and 32 minibatches an update); the time limit terminal, as in their code.
    "toy-hrl4in": Preset(
        "HRL4IN on the toy env, the authors' released toy settings (GRU 512, 256 envs × 128)",
        TrainConfig(
            algo="hrl4in",
            env=EnvConfig(timeout_terminal=True),
            network=NetworkConfig(hidden_size=256, gru_size=512),
            ppo=PPOConfig(
                lr=1e-3, clip_eps=0.1, anneal_clip=True, ent_coef=0.03, num_minibatches=32
            ),
            hrl=HRLConfig(
                hl=PPOConfig(lr=1e-5, gamma=0.999, clip_eps=0.1, ent_coef=0.03, num_minibatches=32),
                option_len=4,
                intrinsic="original",
            ),
            num_envs=256,
            num_steps=128,
            total_env_steps=20_000_000,
            chunk_updates=10,
        ),
    ),
    # The paper's hyperparameter table; it gives no env count, so 32 as in the authors' script.
    "toy-hrl4in-paper": Preset(
        "HRL4IN on the toy env with the paper table's hyperparameters (GRU 512, 32 envs × 256)",
        TrainConfig(
            algo="hrl4in",
            network=NetworkConfig(hidden_size=256, gru_size=512),
            ppo=PPOConfig(lr=1e-4, clip_eps=0.2, anneal_clip=True, ent_coef=0.01),
            hrl=HRLConfig(
                hl=PPOConfig(lr=1e-5, gamma=0.99, clip_eps=0.2, ent_coef=0.01),
                option_len=4,
                intrinsic="paper",
                intrinsic_scale=30.0,
                hl_freeze_updates=500,
                subgoal_init_std=(0.2, 0.2, 0.5, 0.5),
                subgoal_min_std=(0.1, 0.1, 0.25, 0.25),
            ),
            num_envs=32,
            num_steps=256,
            total_env_steps=20_480_000,  # 2500 updates
            chunk_updates=20,
        ),
    ),
    # The CLI default: HRL4IN that learns the full toy task in minutes on a laptop CPU, with our
    # per-cell shaping (0.1 per cell), not the authors' (Δφ/φ0), and an HL discounted per env step
    # (smdp, γ 0.99, lr 3e-4) so that short paths pay; why: benchmarks/RESULTS.md.
    "toy-hrl4in-quick": Preset(
        "HRL4IN on the toy env, small GRU, our per-cell shaping; a few minutes on a laptop CPU",
        _HRL4IN_QUICK,
    ),
    # toy-hrl4in-quick's learner with 2× its envs and 4× its updates, for 7 seeds vmapped on one
    # GPU (small GRUs are launch-bound there); why this batch: benchmarks/RESULTS.md.
    "toy-hrl4in-gpu": Preset(
        "HRL4IN on the toy env, small GRU, our per-cell shaping, 64 envs × 128, 2000 updates",
        _HRL4IN_GPU,
    ),
    # toy-hrl4in-gpu with the HL subgoal std decayed linearly to 0.25× the authors' floor by the
    # last update, for shorter sampled paths (README: the subgoal std decay).
    "toy-hrl4in-decay": Preset(
        "toy-hrl4in-gpu, subgoal std decayed to 0.25× by the end; the 7-seed H100 reproduction",
        dataclasses.replace(
            _HRL4IN_GPU, hrl=dataclasses.replace(_HRL4IN_GPU.hrl, subgoal_std_final=0.25)
        ),
    ),
}


# The door env: GRU 512 / Dense 256 at both levels as in the paper, the 16×16 depth image through
# strided convs (3×3 kernels, strides 2/1/1: 16 → 7 → 5 → 3 pixels, 32 channels, 288 features).
_DOOR_NETWORK = NetworkConfig(
    hidden_size=256, gru_size=512, conv_kernels=(3, 3, 3), conv_strides=(2, 1, 1)
)
# 4096 envs × 128 steps (95 updates of 524,288 env steps), 32 minibatches at each level. On a GPU
# the door's step is latency-bound below a few thousand envs (HRL4IN trains 5.2× faster at 4096
# than at 256), and in one-seed checks at 256 envs × 4 minibatches HRL4IN's selector collapsed to
# base-only by 8.5M env steps while at 4096 × 32 it did not (benchmarks/RESULTS.md, door training).
_DOOR_BUDGET = dict(num_envs=4096, num_steps=128, total_env_steps=50_000_000, chunk_updates=5)
_DOOR_MINIBATCHES = 32

# The authors' door (Gibson) script, its LL/HL settings and terminal time limit, with the batch
# above instead of their 1 env × 1024 steps in 1 minibatch, and the HL's lr 1e-4 (theirs 1e-5):
# the batch gives the HL 16× fewer Adam steps over 50M env steps (12,160 against ≈ 195k), and at
# 1e-5 its subgoal std can move by ≤ 0.06 of 0.6 m; in one-seed checks at 4096 envs HRL4IN reached
# 0.42 success at 50M with 1e-4 against 0.034 with 1e-5 (benchmarks/RESULTS.md, door training).
_DOOR_HRL4IN = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(name="door", timeout_terminal=True, door=DoorConfig()),
    network=_DOOR_NETWORK,
    ppo=PPOConfig(
        lr=1e-4, clip_eps=0.1, anneal_clip=True, ent_coef=0.01, num_minibatches=_DOOR_MINIBATCHES
    ),
    hrl=HRLConfig(
        hl=PPOConfig(
            lr=1e-4, gamma=0.99, clip_eps=0.1, ent_coef=0.01, num_minibatches=_DOOR_MINIBATCHES
        ),
        intrinsic="paper",
        intrinsic_scale=30.0,
    ),
    **_DOOR_BUDGET,
)


def _door_ablation(**door_fields) -> TrainConfig:
    """`door-hrl4in` with some reward weights of the door env changed."""
    env = dataclasses.replace(
        _DOOR_HRL4IN.env, door=dataclasses.replace(_DOOR_HRL4IN.env.door, **door_fields)
    )
    return dataclasses.replace(_DOOR_HRL4IN, env=env)


DOOR_PRESETS: dict[str, Preset] = {
    "door-hrl4in": Preset(
        "HRL4IN on the door env, the authors' door script, 4096 envs × 128, HL lr 1e-4 (50M steps)",
        _DOOR_HRL4IN,
    ),
    # The paper's flat baseline: its table's PPO (no run script was released) with the same
    # reward, network, envs, env steps and time-limit handling as door-hrl4in.
    "door-ppo": Preset(
        "flat recurrent PPO on the door env, the paper table, door-hrl4in's reward and env steps",
        dataclasses.replace(
            _DOOR_HRL4IN,
            algo="ppo",
            ppo=PPOConfig(
                lr=1e-4, gamma=0.99, clip_eps=0.2, ent_coef=0.01, num_minibatches=_DOOR_MINIBATCHES
            ),
        ),
    ),
    "door-hrl4in-no-selector": Preset(
        "door-hrl4in without the embodiment selector (always base+arm): the paper's ablation",
        dataclasses.replace(
            _DOOR_HRL4IN, hrl=dataclasses.replace(_DOOR_HRL4IN.hrl, use_selector=False)
        ),
    ),
    "door-hrl4in-no-energy": Preset(
        "door-hrl4in without the energy penalty (r_energy weight 0): the paper's ablation",
        _door_ablation(reward_energy=0.0),
    ),
    "door-hrl4in-no-collision": Preset(
        "door-hrl4in without the collision penalty (r_collision weight 0): the paper's ablation",
        _door_ablation(reward_collision=0.0),
    ),
    "door-hrl4in-no-progress": Preset(
        "door-hrl4in without the progress reward (r_progress weight 0): the paper's ablation",
        _door_ablation(reward_progress=0.0),
    ),
    # spec hac.md's parity settings (HACConfig's defaults: H 50, λ 0.3, 2 hindsight goals,
    # γ 0.98, 3×64 MLPs, batch 1024, 40 gradient steps per 1000 env steps, 500 episodes stored,
    # the 0.05 m subgoal box) on 64 envs × 1000 steps, door-hrl4in's env steps; no depth image.
    "door-hac": Preset(
        "HAC on the door env, the HAC spec's parity settings (H 50, 64 envs × 1000, 50M steps)",
        TrainConfig(
            algo="hac",
            env=EnvConfig(name="door", door=DoorConfig(depth_resolution=None)),
            hac=HACConfig(),
            num_envs=64,
            num_steps=1000,
            total_env_steps=50_000_000,  # 781 updates
            chunk_updates=10,
        ),
    ),
}

# HAC's sanity check: the point env, solved on a laptop CPU in under a minute (the learner's CPU
# test trains this preset). Twice the official gradient steps per env step: every seed of 6
# tried reached greedy success >= 0.95 by 100 updates (1 of 6 not with 40 per 1000).
POINT_PRESETS: dict[str, Preset] = {
    "point-hac": Preset(
        "HAC on the point env (H 10, 8 envs × 50), solved in under a minute on a laptop CPU",
        TrainConfig(
            algo="hac",
            env=EnvConfig(name="point", point=PointConfig(max_steps=50)),
            hac=HACConfig(
                horizon=10, batch_size=256, grad_steps_per_1k_steps=80.0, learning_starts=0
            ),
            ppo=PPOConfig(num_minibatches=1),
            num_envs=8,
            num_steps=50,
            total_env_steps=40_000,  # 100 updates
            chunk_updates=20,
        ),
    ),
}
PRESETS: dict[str, Preset] = {**TOY_PRESETS, **DOOR_PRESETS, **POINT_PRESETS}

DEFAULT_PRESET = "toy-hrl4in-quick"
