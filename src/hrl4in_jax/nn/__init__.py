"""Networks: encoders, the GRU core, action heads and their distributions (Flax Linen)."""
