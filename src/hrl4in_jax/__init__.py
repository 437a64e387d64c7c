"""hrl4in_jax: HRL4IN (hierarchical RL for interactive navigation) end to end in JAX."""

__version__ = "0.1.0"


def __getattr__(name: str):
    """`save_policy` / `load_policy` (from `hrl4in_jax.policy_file`), imported on first use."""
    if name in ("save_policy", "load_policy"):
        from hrl4in_jax import policy_file

        return getattr(policy_file, name)
    raise AttributeError(f"module 'hrl4in_jax' has no attribute {name!r}")
