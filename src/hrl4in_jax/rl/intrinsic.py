"""The LL's intrinsic reward for approaching the option's subgoal, in two forms.

`paper`: r = scale·(D_t − D_{t+1}) with D the masked L2 distance to x* times the env's
`distance_scale`, so D is in the units the paper states the reward in (the door env: metres; the
toy: its normalised units, scale 1).
`original`: r = φ_t − φ_{t+1} with the env's own potential φ (the authors' toy L1 + heading).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hrl4in_jax.envs.core import SubgoalSpace

FORMS = ("paper", "original")


def masked_distance(
    space: SubgoalSpace, subgoal_abs: jax.Array, x: jax.Array, mask: jax.Array
) -> jax.Array:
    """‖m ⊙ (x* − x)‖₂ with the env's wrapped difference, in the env's normalised units."""
    return jnp.linalg.norm(space.difference(subgoal_abs, x) * mask, axis=-1)


def intrinsic_reward(
    space: SubgoalSpace,
    form: str,
    subgoal_abs: jax.Array,
    x: jax.Array,
    x_next: jax.Array,
    mask: jax.Array,
    scale: float,
) -> jax.Array:
    """The reward for the LL step from `x` to `x_next` towards `subgoal_abs`."""
    if form == "paper":
        before = space.distance_scale * masked_distance(space, subgoal_abs, x, mask)
        after = space.distance_scale * masked_distance(space, subgoal_abs, x_next, mask)
        return scale * (before - after)
    if form == "original":
        if space.potential is None:
            raise ValueError("hrl.intrinsic: 'original' needs an env potential; use 'paper'")
        return space.potential(subgoal_abs, x, mask) - space.potential(subgoal_abs, x_next, mask)
    raise ValueError(f"hrl.intrinsic: expected one of {', '.join(FORMS)}, got {form!r}")
