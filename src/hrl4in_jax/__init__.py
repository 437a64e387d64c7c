"""hrl4in_jax: HRL4IN (hierarchical RL for interactive navigation) end to end in JAX."""

__version__ = "0.1.0"
