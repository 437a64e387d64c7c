"""Networks: encoders, the GRU core, action heads and their distributions (Flax Linen)."""

from hrl4in_jax.nn.actor_critic import GRU, ActorCritic, SpatialEncoder, unroll
from hrl4in_jax.nn.distributions import DiagGaussian, MultiCategorical, Product
from hrl4in_jax.nn.heads import GaussianHead, MultiDiscreteHead, ProductHead, inverse_softplus

__all__ = [
    "GRU",
    "ActorCritic",
    "DiagGaussian",
    "GaussianHead",
    "MultiCategorical",
    "MultiDiscreteHead",
    "Product",
    "ProductHead",
    "SpatialEncoder",
    "inverse_softplus",
    "unroll",
]
