"""Named training presets: data, not code paths. Adding one is one entry in `TOY_PRESETS` or
`DOOR_PRESETS` (together `PRESETS`).

`python -m hrl4in_jax.train PRESET [--field value ...]` starts from the preset and applies the
overrides; `python -m hrl4in_jax.train` alone runs `DEFAULT_PRESET`.
"""

from __future__ import annotations

import dataclasses

from hrl4in_jax.config import EnvConfig, HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.door.config import DoorConfig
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
    # The authors' released toy script (train_hrl_toy_env.py + run_train_toy_env.sh), with its
    # 32 envs × 1024 steps reshaped to 256 envs × 128 steps: the same 32768 samples and 32
    # minibatches (of 8 whole env sequences) per update, 8× fewer sequential rollout steps.
    # Like the authors' code it treats the time limit as terminal: with γ_HL = 0.999 per option
    # a bootstrapped time-out is worth almost as much as success, which starves the HL of signal.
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
    # The paper's table: LL/HL lr 1e-4/1e-5, HL frozen for 500 updates, γ 0.99 at both levels,
    # clip 0.2, entropy 0.01, 4 epochs × 8 minibatches, 256 rollout steps, 30·ΔL2 intrinsic
    # reward and subgoal std init [0.2, 0.2, 0.5, 0.5]. The env count is not given; 32 as in the
    # authors' script.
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
    # The no-argument default: HRL4IN that learns the full toy task in minutes on a laptop CPU.
    # Small networks, the authors' LL settings, the time limit terminal as in their code, and
    # our per-cell shaping (0.1 per cell), not the authors' (Δφ/φ0): without shaping the first
    # successes come too rarely for a CPU-sized run. The HL differs from the authors' (γ 0.999
    # once per option, lr 1e-5):
    # - hl_return smdp with γ 0.99 per env step: with the per-cell shaping and γ ≈ 1 per option the
    #   HL's value is ≈ 10 + 0.1·Φ(s) whatever the path, so short paths earn nothing; γ^k per
    #   option of k steps gives the flat learner's time pressure (γ 0.99 once per option was
    #   worse: a seed collapsed to base-only);
    # - lr 3e-4 (1e-5 is far too slow for this budget; 1e-4 solves later and longer).
    # Measured on CPU (2 seeds × 4.1M, stochastic policy on all 5184 starts; success, then the
    # mean success length as a multiple of the BFS optimum, seeds 0/1): the authors' HL with lr
    # 1e-4 0.977/0.990 (best seed 9.06×; greedy 0.05 success); smdp γ 0.99 with lr 1e-4
    # 0.985/1.000 at 9.05×/2.17×; smdp γ 0.99 with lr 3e-4 (this) 0.999/1.000 at 1.41×/1.75×,
    # greedy 1.000/1.000 at 1.11×/1.26×; re-run by experiments/toy_reproduction.py (2 threads,
    # so other bits): 1.000/1.000, best seed 1.27×, greedy 1.06×.
    "toy-hrl4in-quick": Preset(
        "HRL4IN on the toy env, small GRU, our per-cell shaping; a few minutes on a laptop CPU",
        _HRL4IN_QUICK,
    ),
    # The GPU reproduction: 7 seeds vmapped in one program on one GPU in minutes. The learner of
    # toy-hrl4in-quick (measured above) with 2× its envs and 4× its updates. What differs from
    # the authors' toy settings (toy-hrl4in), and why:
    # - GRU 64 / Dense 64 instead of 512 / 256: the task needs no more, and small GRUs are
    #   launch-bound on a GPU, so 7 seeds cost about what one does;
    # - our per-cell shaping (0.1 per cell), as in toy-hrl4in-quick (without shaping the
    #   CPU-scale HL collapsed);
    # - 64 envs × 128 steps with minibatches of 8 whole env sequences (the quick preset's
    #   minibatch) instead of 256 × 128: PPO's change per update is bounded, so the number of
    #   updates is what limits learning. At equal env steps (4.2M, 1 seed) 256 envs × 128 in 32
    #   minibatches reached 0.16 training success (0.31 with this HL) where 32 × 128 was at
    #   0.94–0.98; 64 × 128 learns faster per update than 32 × 128 (training success 1.00 at
    #   300 updates against 0.99/1.00 at 600);
    # - the HL of toy-hrl4in-quick: smdp γ 0.99 per env step, lr 3e-4 (authors: γ 0.999 once
    #   per option, lr 1e-5).
    # Measured on CPU at half this budget (1000 updates = 8.2M steps, 2 seeds, all 5184 starts):
    # success 1.000/1.000 at 1.57×/1.37× the BFS optimum sampling, 1.11×/1.14× greedy; seed 0's
    # greedy HL picks base-only 76 %, arm-only 24 % and reaches 59 % of its subgoals. With HL lr
    # 1e-4 instead: 1.26×/1.23×, greedy 1.06×/1.05×, but the HL degenerates to base+arm ≈ 100 %
    # with 1–6 % subgoal success.
    "toy-hrl4in-gpu": Preset(
        "HRL4IN on the toy env, small GRU, our per-cell shaping, 64 envs × 128, 2000 updates",
        _HRL4IN_GPU,
    ),
    # toy-hrl4in-gpu with the HL subgoal std decayed linearly to 0.25× the authors' floor by the
    # last update. The sampled episodes' extra length over greedy is the subgoal noise: at the
    # floor (0.1 = half a cell) a subgoal rounds to a wrong cell or heading ~1/3 of the time.
    # toy-hrl4in-gpu's 7 H100 seeds at update 1650 reach 1.21–1.54× the optimum sampling, and
    # 1.05–1.13× when evaluated with the std scaled by 0.25. Trained with the decay (CPU, 4 seeds:
    # --seed 0 and 1, 2 runs each, 16.4M steps each, all 5184 starts): success 1.000 everywhere at
    # 1.08/1.10/1.04/1.08× sampling (constant std, same seeds: 1.23/1.20/1.23/1.65×),
    # 1.07/1.09/1.02/1.07× greedy (1.06/1.03/1.06/1.13×), and 46–69 % of subgoals reached
    # (constant: 5–42 %). Re-run after the GRU backward change (session 8, same seeds): 1.09/1.02×
    # and 1.03× for three, while seed 1.0 never selects base+arm (0.967 success, 1.58×) — the
    # decay does not rule out a poor local optimum (README). Its 7-seed CPU reproduction
    # (experiments/results/toy_cpu_decay): 6/7 solved, all six at 1.02-1.09x sampling, the
    # seventh at 0.43 success; on one H100 (experiments/results/toy) 7/7 solved, best 1.02×. At
    # toy-hrl4in-quick's 4.1M steps
    # the decay comes too early (of 2 seeds, one never solved), so only the long preset has it.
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
_DOOR_BUDGET = dict(num_envs=256, num_steps=128, total_env_steps=50_000_000, chunk_updates=20)

# The authors' door (Gibson) script adapted to many envs: their LL/HL (lr 1e-4 / 1e-5, γ 0.99 at
# both levels, clip 0.1 with the LL's decaying, entropy 0.01, 4 epochs, 30·ΔL2 intrinsic reward in
# metres, T = 50 and the subgoal std [0.6, 0.6, 0.1] m with floor 0.05 m, the env's HRL
# defaults), the time limit terminal as in their code. Changed: 256 envs × 128 steps (32768
# samples an update, 1525 updates in 50M steps) in 4 minibatches of 64 whole env sequences,
# where theirs stepped 1 env × 1024 in one minibatch: on a GPU many envs are nearly free.
_DOOR_HRL4IN = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(name="door", timeout_terminal=True, door=DoorConfig()),
    network=_DOOR_NETWORK,
    ppo=PPOConfig(lr=1e-4, clip_eps=0.1, anneal_clip=True, ent_coef=0.01, num_minibatches=4),
    hrl=HRLConfig(
        hl=PPOConfig(lr=1e-5, gamma=0.99, clip_eps=0.1, ent_coef=0.01, num_minibatches=4),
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
        "HRL4IN on the door env, the authors' door script with 256 envs × 128 (50M steps)",
        _DOOR_HRL4IN,
    ),
    # The paper's flat baseline: its table's PPO (no run script was released) with the same
    # reward, network, envs, env steps and time-limit handling as door-hrl4in.
    "door-ppo": Preset(
        "flat recurrent PPO on the door env, the paper table, door-hrl4in's reward and env steps",
        dataclasses.replace(
            _DOOR_HRL4IN,
            algo="ppo",
            ppo=PPOConfig(lr=1e-4, gamma=0.99, clip_eps=0.2, ent_coef=0.01, num_minibatches=4),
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
}
PRESETS: dict[str, Preset] = {**TOY_PRESETS, **DOOR_PRESETS}

DEFAULT_PRESET = "toy-hrl4in-quick"
