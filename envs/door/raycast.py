"""Depth rays against the scene's static boxes and floor plane, fused over rays × geoms.

`mjx.ray` casts one ray at a time against every geom type; the depth camera only sees boxes and a
plane (geom group `STATIC_GEOM_GROUP`), so here each ray meets those few geoms in a chain of
elementwise ops unrolled over the geoms (no matmul, no reduction but the running minimum), which
XLA fuses into one kernel instead of materialising intersections per geom type.
`tests/envs/door/test_door_raycast.py` checks it against `mjx.ray`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from hrl4in_jax.envs.door import constants as C

_BOX, _PLANE = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_PLANE)
_MIN_VAL = mujoco.mjMINVAL  # a plane is hit only by rays that point at its front by this much


@dataclasses.dataclass(frozen=True)
class StaticScene:
    """The geoms depth rays can hit: ids, which are planes, and their half sizes."""

    geoms: np.ndarray  # [G] geom ids
    is_plane: np.ndarray  # [G]
    half_size: np.ndarray  # [G, 3] box half sizes; a plane's x/y half extents (0 = unbounded)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> StaticScene:
        geoms = np.flatnonzero(model.geom_group == C.STATIC_GEOM_GROUP)
        for g in geoms:
            if model.geom_type[g] not in (_BOX, _PLANE):
                name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
                kind = mujoco.mjtGeom(model.geom_type[g]).name
                raise ValueError(
                    f"MJCF: depth rays hit boxes and planes in geom group "
                    f"{C.STATIC_GEOM_GROUP}; geom {name!r} is {kind}"
                )
        is_plane = model.geom_type[geoms] == _PLANE
        return cls(geoms, is_plane, model.geom_size[geoms].astype(np.float32))


def ray_distances(
    scene: StaticScene,
    geom_xpos: jax.Array,
    geom_xmat: jax.Array,
    origin: jax.Array,
    dirs: jax.Array,
) -> jax.Array:
    """Distance along each unit ray `dirs [R, 3]` from `origin [3]` to the nearest scene geom.

    -1 where a ray hits nothing, as `mjx.ray` reports it.
    """
    nearest = jnp.full(dirs.shape[:1], jnp.inf, dirs.dtype)
    for g, is_plane, half in zip(scene.geoms, scene.is_plane, scene.half_size, strict=True):
        mat = geom_xmat[g]  # [3, 3], columns: the geom's axes in the world frame
        p = (origin - geom_xpos[g]) @ mat  # [3] the origin in the geom's frame
        # the directions in the geom's frame, one [R] array per axis
        v = [sum(dirs[:, i] * mat[i, j] for i in range(3)) for j in range(3)]
        hit = _plane(p, v, half) if is_plane else _box(p, v, half)
        nearest = jnp.minimum(nearest, hit)
    return jnp.where(jnp.isfinite(nearest), nearest, -1.0)


def _box(p: jax.Array, v: list[jax.Array], half: np.ndarray) -> jax.Array:
    """Slab test `[R]`: the entry distance, the exit one from inside, inf for a miss."""
    near, far = -jnp.inf, jnp.inf
    for j in range(3):
        safe = jnp.where(v[j] == 0.0, jnp.float32(1e-30), v[j])
        t1, t2 = (-half[j] - p[j]) / safe, (half[j] - p[j]) / safe
        near = jnp.maximum(near, jnp.minimum(t1, t2))
        far = jnp.minimum(far, jnp.maximum(t1, t2))
    hit = (far >= near) & (far >= 0.0)
    return jnp.where(hit, jnp.where(near >= 0.0, near, far), jnp.inf)


def _plane(p: jax.Array, v: list[jax.Array], half: np.ndarray) -> jax.Array:
    """Hits `[R]` on the local z = 0 plane from its front, within its rectangle (if bounded)."""
    x = -p[2] / jnp.where(v[2] == 0.0, -_MIN_VAL, v[2])
    valid = (v[2] <= -_MIN_VAL) & (x >= 0.0)
    for j in range(2):
        if half[j] > 0.0:
            valid &= jnp.abs(p[j] + x * v[j]) <= half[j]
    return jnp.where(valid, x, jnp.inf)
