"""hrl4in_jax: HRL4IN (hierarchical RL for interactive navigation) end to end in JAX."""

from hrl4in_jax import xla_flags

xla_flags.apply()

__version__ = "0.1.0"
