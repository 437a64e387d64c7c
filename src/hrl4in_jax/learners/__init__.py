"""Learners: flat PPO (`ppo`), HRL4IN (`hrl4in`) and HAC (`hac`), each module's
`learner(config) -> Learner` found by algo name through `registry`."""
