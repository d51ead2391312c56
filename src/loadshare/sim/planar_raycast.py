"""Exact planar ray casting of a LIDAR fan against vertical prisms, as ``mujoco.mj_multiRay`` does it.

A horizontal ray meets an upright box, cylinder or capsule where it meets the geom's horizontal
cross-section at the ray's height: a rectangle (box), a circle (cylinder, the cylindrical part of a
capsule) or a smaller circle (a capsule's hemispherical cap, radius² = r² − (|z| − h)²). This
module casts a fan of rays in the plane against such cross-sections with MuJoCo's own arithmetic
(``engine_ray.c``: ``ray_box``, ``ray_cylinder``, ``ray_capsule``, ``ray_quad``), so the distances
equal ``mj_multiRay``'s, usually to the bit:

- a ray starting inside a cross-section reports where it leaves it (MuJoCo's face and quadratic
  tests accept any non-negative solution), a ray starting on the boundary and leaving reports 0;
- a tangent ray hits a circle when the quadratic's discriminant is not negative (MuJoCo 4.0;
  3.x asked for at least ``mjMINVAL``); a rectangle's edge counts as inside (``|p| <= half
  extent``), a face nearly parallel to the ray (``|direction| <= mjMINVAL`` across it) is not
  tested;
- of equal distances the lower geom id wins (MuJoCo loops the geoms in id order, strictly closer
  replaces).

What makes it fast is culling by angle: the beams of a fan are evenly spaced, so each
cross-section is tested only against the beams inside its angular extent seen from the origin
(exact extent plus a margin of ``ANGLE_MARGIN_RAD`` and one beam each side), all beams when the
origin lies inside it. Ray by ray the test is MuJoCo's, so the culling changes nothing but the time.

Two semantics differ from ``mj_multiRay`` on purpose and are the caller's to reproduce:
``mj_multiRay`` drops a geom only when its bounding sphere lies beyond ``cutoff`` and otherwise
reports its hit at any distance; :func:`cast_fan` reports -1 for every hit beyond ``range_max_m``
(apply ``dist > cutoff → -1`` to ``mj_multiRay``'s output to compare). And the planar reduction is
exact only for geoms whose axis is vertical and whose vertical extent is not within
``EXTENT_BAND_M`` of the ray height: :func:`vertical_prism_sections` reports anything else so that
the caller falls back to ``mj_multiRay``.

The casts are compiled (numba) in :mod:`loadshare.sim._planar_raycast_kernels`
(:func:`~loadshare.sim._planar_raycast_kernels.cast_lidar_planar`, ``cast_fan``,
``vertical_prism_sections``, ``fan_directions``), with the constants named below; this module
holds the model-side geom selection (:func:`ray_visible_geoms`).

Section rows (``sections[k]``, :data:`SECTION_FIELDS` columns): ``cx, cy`` the centre [m],
``ux, uy`` and ``vx, vy`` the section's local x and y axes in the world (unit vectors: a geom's
``xmat`` columns 0 and 1), then for a :data:`RECTANGLE` the half extents ``hx, hy`` [m] along
them, for a :data:`CIRCLE` ``r²`` [m²] and an offset ``o`` [m²] with radius² = r² − o (o = 0
for a cylinder, the squared height above the cap's centre for a capsule cap; kept apart because
MuJoCo sums ``x² + y² + o − r²`` in that order), and ``e0, e1`` [m], added to the origin's
coordinates in the section's frame: the out-of-plane terms of MuJoCo's ``ray_map`` (``xmat[6]·Δz``,
``xmat[7]·Δz``, of order 1e-16 m for a geom whose axes MuJoCo rotated by π), 0 for a problem that
is planar from the start.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from loadshare.arrays import IntArray
from loadshare.sim._planar_raycast_kernels import GEOM_BOX, GEOM_CAPSULE, GEOM_CYLINDER

PLANAR_GEOM_TYPES = (GEOM_BOX, GEOM_CYLINDER, GEOM_CAPSULE)


def ray_visible_geoms(
    model: mujoco.MjModel,
    geomgroup: NDArray[np.uint8],
    flg_static: bool = True,
    bodyexclude: int = -1,
) -> IntArray:
    """Ids of the geoms ``mj_ray``/``mj_multiRay`` would test, in id order.

    The model-side rules of MuJoCo's ``ray_eliminate``: not on ``bodyexclude``, not transparent
    (geom alpha 0 without a material, or material alpha 0), static geoms only with ``flg_static``,
    and the geom's group (clamped into 0–5) enabled in ``geomgroup``.

    Args:
        model: the compiled model.
        geomgroup: (6,) 1 where a geom group is visible.
        flg_static: whether geoms welded to the world count.
        bodyexclude: a body whose geoms are skipped, -1 for none.

    Returns:
        (k,) int64 geom ids.
    """
    g = np.arange(model.ngeom)
    body = model.geom_bodyid
    matid = model.geom_matid
    alpha = model.geom_rgba[:, 3].copy()
    has_mat = matid >= 0
    alpha[has_mat] = model.mat_rgba[matid[has_mat], 3]
    group = np.clip(model.geom_group, 0, mujoco.mjNGROUP - 1)
    keep = (body != bodyexclude) & (alpha != 0) & (np.asarray(geomgroup)[group] != 0)
    if not flg_static:
        keep &= model.body_weldid[body] != 0
    return g[keep].astype(np.int64)
