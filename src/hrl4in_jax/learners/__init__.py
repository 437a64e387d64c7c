"""Learners: `make_train(config)` for flat PPO and HRL4IN."""
