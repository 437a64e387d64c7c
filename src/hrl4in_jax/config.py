"""Typed, frozen training configs; every field is overridable from the CLI (tyro).

`TrainConfig.validate()` checks every field before anything compiles and raises a one-line
`ValueError` naming the field and what is allowed.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from hrl4in_jax.envs.config_checks import check_positive_int as _check_positive_int
from hrl4in_jax.envs.core import HRLDefaults
from hrl4in_jax.envs.door.config import DoorConfig
from hrl4in_jax.envs.point.config import PointConfig
from hrl4in_jax.envs.registry import ENV_NAMES
from hrl4in_jax.envs.toy.config import ToyConfig

ALGOS = ("ppo", "hrl4in", "hac")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Which environment, and its options: each env's typed config is its own section."""

    name: Literal["toy", "door", "point"] = "toy"
    timeout_terminal: bool = False
    """Treat the time limit as terminal (the authors' code) instead of bootstrapping on it."""
    stagger_starts: bool = False
    """Begin each env's first episode at a random step of its time limit, spreading the limits."""
    toy: ToyConfig = ToyConfig()
    door: DoorConfig = DoorConfig()
    point: PointConfig = PointConfig()

    @property
    def options(self) -> Any:
        """The typed config of the env `name` (its section)."""
        return getattr(self, self.name)

    @property
    def max_steps(self) -> int:
        """The chosen env's time limit in env steps."""
        return self.options.max_steps

    def validate(self) -> None:
        _check_choice("env.name", self.name, ENV_NAMES)
        self.options.validate(f"env.{self.name}")


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """Per-level actor-critic: Dense trunk → GRU → value and action heads."""

    hidden_size: int = 256
    gru_size: int = 512
    conv_features: tuple[int, int, int] = (32, 64, 32)
    """Channels of the 3 convs of the spatial encoder (toy global map, door depth)."""
    conv_kernels: tuple[int, int, int] = (3, 3, 3)
    conv_strides: tuple[int, int, int] = (1, 1, 1)
    action_std_init: float = 0.33
    """Gaussian (continuous) action heads: initial std."""
    action_std_min: float = 0.1
    """Gaussian (continuous) action heads: the std floor."""
    gru_unroll: int = 1
    """Time steps per iteration of the GRU's sequence scan: a speed knob, the numbers stay."""


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """Recurrent PPO hyperparameters of one learner (flat PPO, or one HRL4IN level)."""

    lr: float = 1e-4
    anneal_lr: bool = True
    """Linear learning-rate decay to 0 over the run."""
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_eps: float = 0.2
    anneal_clip: bool = False
    """Linear clip-ε decay to 0 over the run (the authors' LL)."""
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    update_epochs: int = 4
    num_minibatches: int = 8
    """Minibatches per epoch, each a set of whole env sequences; must divide num_envs."""


INTRINSIC_FORMS = ("paper", "original")
HL_RETURNS = ("original", "smdp")


@dataclasses.dataclass(frozen=True)
class HRLConfig:
    """HRL4IN's two levels: the HL's own PPO and the option mechanics (used when algo=hrl4in).

    The LL uses the top-level `ppo` section; both levels use `network`.
    """

    hl: PPOConfig = PPOConfig(lr=1e-5, gamma=0.999, clip_eps=0.1, ent_coef=0.03)
    option_len: int | None = None
    """T: the most LL steps an option lasts; None: the env's (toy 4, door 50)."""
    intrinsic: Literal["paper", "original"] = "original"
    """LL reward: 'paper' scale·ΔL2 to the subgoal, or 'original' (the env's potential)."""
    intrinsic_scale: float = 30.0
    """The 'paper' intrinsic reward's scale."""
    hl_return: Literal["original", "smdp"] = "original"
    """HL discount per option: γ once ('original') or γ^k for k steps ('smdp')."""
    hl_freeze_updates: int = 0
    """The HL acts but neither its params nor its optimizer state change for this many updates."""
    use_selector: bool = True
    """False: the ablation without embodiment selector (always base+arm)."""
    subgoal_init_std: tuple[float, ...] | None = None
    """The HL subgoal std at the start, per subgoal dim (normalised units); None: the env's."""
    subgoal_min_std: tuple[float, ...] | None = None
    """The HL subgoal std floor, per subgoal dim; None: the env's."""
    subgoal_std_final: float = 1.0
    """HL subgoal std multiplier at the last update, linear from 1 (1: the authors' constant)."""

    @property
    def subgoal_std_scheduled(self) -> bool:
        """Whether the HL subgoal std follows a schedule (and the HL carries its scale)."""
        return self.subgoal_std_final != 1.0

    def with_defaults(self, defaults: HRLDefaults) -> HRLConfig:
        """This config with every unset (None) option field taken from the env's defaults."""
        unset = {
            name: getattr(defaults, name)
            for name in ("option_len", "subgoal_init_std", "subgoal_min_std")
            if getattr(self, name) is None
        }
        return dataclasses.replace(self, **unset)

    def validate(self, num_envs: int) -> None:
        validate_ppo("hrl.hl", self.hl, num_envs)
        if self.option_len is not None:
            _check_positive_int("hrl.option_len", self.option_len)
        _check_choice("hrl.intrinsic", self.intrinsic, INTRINSIC_FORMS)
        _check_positive_float("hrl.intrinsic_scale", self.intrinsic_scale)
        _check_choice("hrl.hl_return", self.hl_return, HL_RETURNS)
        if not isinstance(self.hl_freeze_updates, int) or self.hl_freeze_updates < 0:
            raise ValueError(
                f"hrl.hl_freeze_updates: expected a non-negative integer, "
                f"got {self.hl_freeze_updates!r}"
            )
        for name in ("subgoal_init_std", "subgoal_min_std"):
            for i, v in enumerate(getattr(self, name) or ()):
                _check_positive_float(f"hrl.{name}[{i}]", v)
        if not (
            isinstance(self.subgoal_std_final, (int, float)) and 0 < self.subgoal_std_final <= 1
        ):
            raise ValueError(
                "hrl.subgoal_std_final: expected a number in (0, 1], "
                f"got {self.subgoal_std_final!r}"
            )
        init, floor = self.subgoal_init_std, self.subgoal_min_std
        if init is not None and floor is not None and len(init) != len(floor):
            raise ValueError(
                f"hrl.subgoal_min_std: expected {len(self.subgoal_init_std)} values like "
                f"hrl.subgoal_init_std, got {len(self.subgoal_min_std)}"
            )


@dataclasses.dataclass(frozen=True)
class HACConfig:
    """Hierarchical Actor-Critic, two levels (used when algo=hac): spec `hac.md`'s settings.

    Level 1 proposes absolute subgoals in the env's subgoal box; level 0 acts for at most
    `horizon` steps per subgoal. Rewards are 0 on a goal hit, else -1; the env's reward is only
    logged. Both levels are deterministic MLP actors with critics bounded to [-H, 0].
    """

    horizon: int = 50
    """H: the most steps per subgoal, subgoals per top-level sequence, the penalty and Q floor."""
    high_horizon: int | None = None
    """Level 1's own H (its attempt cap, penalty and Q floor); None: `horizon` (the official)."""
    subgoal_test_prob: float = 0.3
    """λ: the chance that a proposed subgoal is tested (level 0 greedy, penalty if missed)."""
    subgoal_threshold: tuple[float, ...] | None = None
    """Level 0's box test, per subgoal dim in the env's units; None: the env's."""
    her_goals: int = 2
    """n: hindsight goals per sequence (the final state's among them)."""
    gamma: float = 0.98
    hidden: tuple[int, ...] = (64, 64, 64)
    """Hidden layer widths of every actor and critic MLP."""
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    max_grad_norm: float | None = None
    """Global grad-norm clip of each network; None: none (the official code has none)."""
    batch_size: int = 1024
    grad_steps_per_1k_steps: float = 40.0
    """Gradient steps per level per 1000 env steps collected (the official 40 per episode)."""
    learning_starts: int = 30_000
    """Env steps per seed collected before the first gradient step."""
    random_action_prob: float = 0.3
    """ρ: the chance that an exploring level acts uniformly at random."""
    action_noise: float = 0.2
    """Level 0's Gaussian noise std, as a share of each action's half-range."""
    subgoal_noise: float = 0.2
    """Level 1's Gaussian noise std, as a share of each subgoal dim's half-range."""
    buffer_episodes: int = 500
    """Replay size in episodes: level 0 holds this × min(max_steps, H0·H1) rows, level 1 this ×
    H1 rows, split evenly over the envs (FIFO per env)."""

    @property
    def top_horizon(self) -> int:
        """H1: level 1's horizon."""
        return self.horizon if self.high_horizon is None else self.high_horizon

    def validate(self) -> None:
        _check_positive_int("hac.horizon", self.horizon)
        if self.high_horizon is not None:
            _check_positive_int("hac.high_horizon", self.high_horizon)
        for name in ("subgoal_test_prob", "gamma", "random_action_prob"):
            _check_unit_interval(f"hac.{name}", getattr(self, name))
        for i, v in enumerate(self.subgoal_threshold or ()):
            _check_positive_float(f"hac.subgoal_threshold[{i}]", v)
        for name in ("her_goals", "batch_size", "buffer_episodes"):
            _check_positive_int(f"hac.{name}", getattr(self, name))
        if not self.hidden:
            raise ValueError("hac.hidden: expected at least one layer width, got ()")
        for i, width in enumerate(self.hidden):
            _check_positive_int(f"hac.hidden[{i}]", width)
        for name in ("actor_lr", "critic_lr", "grad_steps_per_1k_steps"):
            _check_positive_float(f"hac.{name}", getattr(self, name))
        if self.max_grad_norm is not None:
            _check_positive_float("hac.max_grad_norm", self.max_grad_norm)
        if not isinstance(self.learning_starts, int) or self.learning_starts < 0:
            raise ValueError(
                "hac.learning_starts: expected a non-negative integer, "
                f"got {self.learning_starts!r}"
            )
        for name in ("action_noise", "subgoal_noise"):
            value = getattr(self, name)
            if not 0 <= value < float("inf"):
                raise ValueError(f"hac.{name}: expected a finite number >= 0, got {value!r}")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """One training run: env, learner, budget, seeds, and the run folder's cadence."""

    algo: Literal["ppo", "hrl4in", "hac"] = "ppo"
    env: EnvConfig = EnvConfig()
    network: NetworkConfig = NetworkConfig()
    ppo: PPOConfig = PPOConfig()
    """Flat PPO, or HRL4IN's low level."""
    hrl: HRLConfig = HRLConfig()
    hac: HACConfig = HACConfig()
    num_envs: int = 64
    num_steps: int = 256
    """Rollout length per update, per env."""
    total_env_steps: int = 1_000_000
    """Budget per seed; rounded down to whole updates of num_envs × num_steps."""
    num_seeds: int = 1
    """Independent runs trained together, vmapped in one program."""
    seed: int = 0
    chunk_updates: int = 10
    """Updates per compiled chunk; logs and checkpoints happen between chunks."""

    @property
    def steps_per_update(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def num_updates(self) -> int:
        return self.total_env_steps // self.steps_per_update

    def validate(self) -> TrainConfig:
        """Raises ValueError naming the first invalid field; returns self when all is well."""
        _check_choice("algo", self.algo, ALGOS)
        for name in ("num_envs", "num_steps", "num_seeds", "chunk_updates"):
            _check_positive_int(name, getattr(self, name))
        self.env.validate()
        _check_positive_int("network.hidden_size", self.network.hidden_size)
        _check_positive_int("network.gru_size", self.network.gru_size)
        _check_positive_int("network.gru_unroll", self.network.gru_unroll)
        for name in ("conv_features", "conv_kernels", "conv_strides"):
            for i, c in enumerate(getattr(self.network, name)):
                _check_positive_int(f"network.{name}[{i}]", c)
        _check_positive_float("network.action_std_init", self.network.action_std_init)
        _check_positive_float("network.action_std_min", self.network.action_std_min)
        validate_ppo("ppo", self.ppo, self.num_envs)
        if self.algo == "hrl4in":
            self.hrl.validate(self.num_envs)
        if self.algo == "hac":
            self.hac.validate()
            if self.env.timeout_terminal:
                raise ValueError(
                    "env.timeout_terminal: HAC bootstraps on time limits (only a goal hit ends "
                    "a value); expected False"
                )
        if self.seed < 0:
            raise ValueError(f"seed: expected a non-negative integer, got {self.seed}")
        if self.num_updates < 1:
            raise ValueError(
                f"total_env_steps: expected at least num_envs × num_steps = "
                f"{self.steps_per_update}, got {self.total_env_steps}"
            )
        return self


def validate_ppo(prefix: str, ppo: PPOConfig, num_envs: int) -> None:
    """Checks one learner's PPO fields; `prefix` names the config section in messages."""
    _check_positive_float(f"{prefix}.lr", ppo.lr)
    for name in ("gamma", "gae_lambda"):
        _check_unit_interval(f"{prefix}.{name}", getattr(ppo, name))
    _check_positive_float(f"{prefix}.clip_eps", ppo.clip_eps)
    for name in ("ent_coef", "vf_coef"):
        value = getattr(ppo, name)
        if not value >= 0:
            raise ValueError(f"{prefix}.{name}: expected a number >= 0, got {value}")
    _check_positive_float(f"{prefix}.max_grad_norm", ppo.max_grad_norm)
    _check_positive_int(f"{prefix}.update_epochs", ppo.update_epochs)
    _check_positive_int(f"{prefix}.num_minibatches", ppo.num_minibatches)
    if num_envs % ppo.num_minibatches:
        raise ValueError(
            f"{prefix}.num_minibatches: expected a divisor of num_envs={num_envs}, "
            f"got {ppo.num_minibatches}"
        )


def _check_choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(allowed)}, got {value!r}")


def _check_positive_float(name: str, value: float) -> None:
    if not value > 0 or value != value or value == float("inf"):
        raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")


def _check_unit_interval(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")
