"""Pure RL pieces over arrays: GAE, PPO loss, rollout storage, option bookkeeping."""
