"""Pure RL pieces over arrays: agents, GAE, PPO loss, rollout storage, option bookkeeping."""

from hrl4in_jax.rl.agent import Agent
from hrl4in_jax.rl.gae import gae
from hrl4in_jax.rl.ppo_loss import (
    masked_mean,
    normalize_advantages,
    ppo_objective,
    recurrent_ppo_loss,
)
from hrl4in_jax.rl.ppo_update import make_optimizer, ppo_epochs
from hrl4in_jax.rl.rollout import RolloutCarry, Transition, collect

__all__ = [
    "Agent",
    "RolloutCarry",
    "Transition",
    "collect",
    "gae",
    "make_optimizer",
    "masked_mean",
    "normalize_advantages",
    "ppo_epochs",
    "ppo_objective",
    "recurrent_ppo_loss",
]
