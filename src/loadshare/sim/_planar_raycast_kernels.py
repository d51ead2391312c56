"""Compiled (numba) kernels of :mod:`loadshare.sim.planar_raycast`: the exact planar LIDAR cast with
MuJoCo's ray-geom arithmetic, culled by angle (the method and the section rows are documented
there), and its constants.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.arrays import FloatArray, IntArray

RECTANGLE = 0
CIRCLE = 1
SECTION_FIELDS = 10  # cx, cy, ux, uy, vx, vy, hx, hy (rectangle) or r², offset (circle), e0, e1

GEOM_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
GEOM_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
GEOM_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)

MJ_MINVAL = 1e-15  # MuJoCo's mjMINVAL: the smallest face-normal direction component ray_box takes
VERTICAL_TOL = 1e-12  # [-] largest horizontal component of a geom's z axis (or the rays' z)
EXTENT_BAND_M = 1e-9  # [m] ray heights this close to a box's or cylinder's top or bottom fall back
ANGLE_MARGIN_RAD = 1e-9  # [rad] widening of each section's angular extent before culling
INSIDE_MARGIN_M = 1e-9  # [m] an origin this close to a section counts as inside (all beams)


@numba.njit(cache=True, nogil=True)
def _hit_rectangle(
    lp0: float, lp1: float, hx: float, hy: float, lv0: float, lv1: float
) -> float:  # pragma: no cover (compiled)
    """``ray_box`` on the four side faces: the nearest non-negative face distance, or -1."""
    x = -1.0
    if abs(lv0) > MJ_MINVAL:
        sol = (-hx - lp0) / lv0
        if sol >= 0.0 and abs(lp1 + sol * lv1) <= hy:
            x = sol
        sol = (hx - lp0) / lv0
        if sol >= 0.0 and abs(lp1 + sol * lv1) <= hy and (x < 0.0 or sol < x):
            x = sol
    if abs(lv1) > MJ_MINVAL:
        sol = (-hy - lp1) / lv1
        if sol >= 0.0 and abs(lp0 + sol * lv0) <= hx and (x < 0.0 or sol < x):
            x = sol
        sol = (hy - lp1) / lv1
        if sol >= 0.0 and abs(lp0 + sol * lv0) <= hx and (x < 0.0 or sol < x):
            x = sol
    return x


@numba.njit(cache=True, nogil=True)
def _hit_circle(
    lp0: float, lp1: float, c: float, lv0: float, lv1: float
) -> float:  # pragma: no cover
    """``ray_quad`` of a·x² + 2b·x + c = 0: the smaller non-negative root, or -1."""
    a = lv0 * lv0 + lv1 * lv1
    b = lv0 * lp0 + lv1 * lp1
    det = b * b - a * c
    if det < 0.0:
        return -1.0
    det = math.sqrt(det)
    x0 = (-b - det) / a
    if x0 >= 0.0:
        return x0
    x1 = (-b + det) / a
    if x1 >= 0.0:
        return x1
    return -1.0


@numba.njit(cache=True, nogil=True)
def _cast_beams(
    i0: int,
    i1: int,
    s: int,
    lp: tuple[float, float, float],
    kinds: IntArray,
    ids: IntArray,
    sections: FloatArray,
    dirs_xy: FloatArray,
    range_max_m: float,
    dist_out: FloatArray,
    id_out: NDArray[np.int32],
) -> None:  # pragma: no cover (compiled)
    """Test beams ``i0..i1`` against section ``s``; keep the nearest hit within range per beam.

    ``lp`` is the origin in the section's frame and the circle's constant term ``c``.
    """
    kind, gid = kinds[s], ids[s]
    ux, uy, vx, vy = sections[s, 2], sections[s, 3], sections[s, 4], sections[s, 5]
    p, q = sections[s, 6], sections[s, 7]
    lp0, lp1, c = lp
    for i in range(i0, i1 + 1):
        ex = dirs_xy[i, 0]
        ey = dirs_xy[i, 1]
        # MuJoCo's ray_map: the direction in the section's frame.
        lv0 = ux * ex + uy * ey
        lv1 = vx * ex + vy * ey
        t = (
            _hit_rectangle(lp0, lp1, p, q, lv0, lv1)
            if kind == RECTANGLE
            else _hit_circle(lp0, lp1, c, lv0, lv1)
        )
        if t >= 0.0 and t <= range_max_m and (dist_out[i] < 0.0 or t < dist_out[i]):
            dist_out[i] = t
            id_out[i] = gid


@numba.njit(cache=True, nogil=True)
def cast_fan(
    origin_xy: FloatArray,
    dirs_xy: FloatArray,
    angle0_rad: float,
    angle_increment_rad: float,
    kinds: IntArray,
    ids: IntArray,
    sections: FloatArray,
    n_sections: int,
    range_max_m: float,
    dist_out: FloatArray,
    id_out: NDArray[np.int32],
) -> None:  # pragma: no cover (compiled)
    """Distance along each ray of an evenly spaced fan to the nearest cross-section.

    Args:
        origin_xy: (2,) ray origin in the world [m].
        dirs_xy: (n, 2) ray directions; ray i must point at ``angle0_rad + i·angle_increment_rad``
            (to well within one increment: the culling uses the angles, the test these vectors).
            Distances are in units of their length (1 for unit vectors).
        angle0_rad: world angle of ray 0 [rad].
        angle_increment_rad: angle from ray i to ray i + 1 [rad], > 0.
        kinds: (m,) :data:`RECTANGLE` or :data:`CIRCLE` per section.
        ids: (m,) the id reported for a hit on each section.
        sections: (m, :data:`SECTION_FIELDS`) section rows (see :mod:`loadshare.sim.planar_raycast`).
        n_sections: how many of the rows are used (the first ``n_sections``).
        range_max_m: hits farther than this are not reported [m].
        dist_out: (n,) written: distance to the nearest hit within range, -1 for none.
        id_out: (n,) written: the section id of that hit, -1 for none.
    """
    n = dirs_xy.shape[0]
    two_pi = 2.0 * math.pi
    fov_end = angle_increment_rad * (n - 1)
    for i in range(n):
        dist_out[i] = -1.0
        id_out[i] = -1
    ox = origin_xy[0]
    oy = origin_xy[1]
    for s in range(n_sections):
        kind = kinds[s]
        cx = sections[s, 0]
        cy = sections[s, 1]
        ux = sections[s, 2]
        uy = sections[s, 3]
        vx = sections[s, 4]
        vy = sections[s, 5]
        p = sections[s, 6]
        q = sections[s, 7]
        dx = ox - cx
        dy = oy - cy
        lp0 = ux * dx + uy * dy + sections[s, 8]
        lp1 = vx * dx + vy * dy + sections[s, 9]
        mx = -dx
        my = -dy
        d_centre = math.sqrt(mx * mx + my * my)
        c = 0.0
        if kind == RECTANGLE:
            bound = math.sqrt(p * p + q * q)
            inside = abs(lp0) <= p + INSIDE_MARGIN_M and abs(lp1) <= q + INSIDE_MARGIN_M
        else:
            c = lp0 * lp0 + lp1 * lp1 + q - p
            bound = math.sqrt(max(p - q, 0.0))
            inside = d_centre <= bound + INSIDE_MARGIN_M
        if d_centre - bound > range_max_m + 1e-6:
            continue
        lp = (lp0, lp1, c)
        if inside:
            _cast_beams(
                0, n - 1, s, lp, kinds, ids, sections, dirs_xy, range_max_m, dist_out, id_out
            )
            continue
        # Angular extent seen from the origin, relative to the direction of the centre: a convex
        # section not containing the origin subtends less than π around it.
        if kind == RECTANGLE:
            lo = 0.0
            hi = 0.0
            for sx in (-1.0, 1.0):
                for sy in (-1.0, 1.0):
                    px = mx + sx * p * ux + sy * q * vx
                    py = my + sx * p * uy + sy * q * vy
                    phi = math.atan2(mx * py - my * px, mx * px + my * py)
                    lo = min(lo, phi)
                    hi = max(hi, phi)
        else:
            half = math.asin(min(bound / d_centre, 1.0))
            lo = -half
            hi = half
        start = math.atan2(my, mx) + lo - ANGLE_MARGIN_RAD - angle0_rad
        width = hi - lo + 2.0 * ANGLE_MARGIN_RAD
        start -= two_pi * math.floor(start / two_pi)
        k = -1
        while start + two_pi * k <= fov_end + angle_increment_rad:
            a0 = start + two_pi * k
            i0 = max(0, math.floor(a0 / angle_increment_rad) - 1)
            i1 = min(n - 1, math.ceil((a0 + width) / angle_increment_rad) + 1)
            if i0 <= i1:
                _cast_beams(
                    i0, i1, s, lp, kinds, ids, sections, dirs_xy, range_max_m, dist_out, id_out
                )
            k += 1


@numba.njit(cache=True, nogil=True)
def vertical_prism_sections(
    pnt: FloatArray,
    geom_ids: IntArray,
    geom_types: IntArray,
    geom_xpos: FloatArray,
    geom_xmat: FloatArray,
    geom_size: FloatArray,
    geom_rbound: FloatArray,
    cutoff_m: float,
    kinds_out: IntArray,
    ids_out: IntArray,
    sections_out: FloatArray,
) -> int:  # pragma: no cover (compiled)
    """The cross-sections of MuJoCo geoms at the height of a horizontal ray fan.

    Geoms whose bounding sphere lies beyond ``cutoff_m`` are skipped (as ``mj_multiRay`` does), as
    are geoms whose vertical extent does not reach the rays' height.

    Args:
        pnt: (3,) ray origin [m].
        geom_ids: (k,) candidate geom ids, increasing (see :func:`loadshare.sim.planar_raycast.ray_visible_geoms`).
        geom_types: (k,) their ``mjtGeom`` types.
        geom_xpos, geom_xmat, geom_size, geom_rbound: MjData/MjModel arrays of all geoms.
        cutoff_m: ``mj_multiRay``'s cutoff [m].
        kinds_out, ids_out: (≥ k,) written: section kinds and geom ids.
        sections_out: (≥ k, :data:`SECTION_FIELDS`) written: section rows.

    Returns:
        The number of sections written, or -1 when a geom within the cutoff is not an upright box,
        cylinder or capsule (axis within ``VERTICAL_TOL`` of vertical), or a box or cylinder whose
        top or bottom lies within the band around the rays' height: the planar cast would not be
        exactly MuJoCo's there.
    """
    k = 0
    for j in range(geom_ids.shape[0]):
        g = geom_ids[j]
        d0 = pnt[0] - geom_xpos[g, 0]
        d1 = pnt[1] - geom_xpos[g, 1]
        d2 = pnt[2] - geom_xpos[g, 2]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        rbound = geom_rbound[g]
        if not math.isfinite(dist):
            return -1
        if dist > cutoff_m + rbound:
            continue
        gtype = geom_types[j]
        if gtype != GEOM_BOX and gtype != GEOM_CYLINDER and gtype != GEOM_CAPSULE:
            return -1
        mat = geom_xmat[g]
        if abs(mat[2]) > VERTICAL_TOL or abs(mat[5]) > VERTICAL_TOL:
            return -1
        # Height of the rays in the geom's frame (ray_map's third row). Along a hit the local height
        # drifts by at most 4·VERTICAL_TOL per metre (tilt of the geom and of the rays).
        lz = mat[2] * d0 + mat[5] * d1 + mat[8] * d2
        band = EXTENT_BAND_M + 4.0 * VERTICAL_TOL * (dist + 2.0 * rbound)
        size = geom_size[g]
        r2 = size[0] * size[0]
        if gtype == GEOM_CAPSULE:
            h = size[1]
            if abs(lz) <= h:
                kind, p, q = CIRCLE, r2, 0.0
            elif lz > 0.0:
                if lz - h >= size[0]:
                    continue
                kind, p, q = CIRCLE, r2, (lz - h) * (lz - h)
            else:
                if -(lz + h) >= size[0]:
                    continue
                kind, p, q = CIRCLE, r2, (lz + h) * (lz + h)
        else:
            h = size[2] if gtype == GEOM_BOX else size[1]
            if abs(abs(lz) - h) <= band:
                return -1
            if abs(lz) > h:
                continue
            if gtype == GEOM_BOX:
                kind, p, q = RECTANGLE, size[0], size[1]
            else:
                kind, p, q = CIRCLE, r2, 0.0
        kinds_out[k] = kind
        ids_out[k] = g
        sections_out[k, 0] = geom_xpos[g, 0]
        sections_out[k, 1] = geom_xpos[g, 1]
        sections_out[k, 2] = mat[0]
        sections_out[k, 3] = mat[3]
        sections_out[k, 4] = mat[1]
        sections_out[k, 5] = mat[4]
        sections_out[k, 6] = p
        sections_out[k, 7] = q
        sections_out[k, 8] = mat[6] * d2
        sections_out[k, 9] = mat[7] * d2
        k += 1
    return k


@numba.njit(cache=True, nogil=True)
def fan_directions(
    laser_xmat: FloatArray, cos_a: FloatArray, sin_a: FloatArray, vec_out: FloatArray
) -> None:  # pragma: no cover (compiled)
    """World directions of beams at angles a in the laser's x-y plane: R · (cos a, sin a, 0).

    Args:
        laser_xmat: (9,) row-major rotation of the laser body in the world.
        cos_a, sin_a: (n,) cosine and sine of each beam's angle in the laser frame.
        vec_out: (n, 3) written: unit directions in the world.
    """
    for i in range(cos_a.shape[0]):
        c = cos_a[i]
        s = sin_a[i]
        vec_out[i, 0] = laser_xmat[0] * c + laser_xmat[1] * s
        vec_out[i, 1] = laser_xmat[3] * c + laser_xmat[4] * s
        vec_out[i, 2] = laser_xmat[6] * c + laser_xmat[7] * s


@numba.njit(cache=True, nogil=True)
def cast_lidar_planar(
    pnt: FloatArray,
    laser_xmat: FloatArray,
    cos_a: FloatArray,
    sin_a: FloatArray,
    angle_min_rad: float,
    angle_increment_rad: float,
    geom_ids: IntArray,
    geom_types: IntArray,
    geom_xpos: FloatArray,
    geom_xmat: FloatArray,
    geom_size: FloatArray,
    geom_rbound: FloatArray,
    range_max_m: float,
    vec_out: FloatArray,
    dist_out: FloatArray,
    id_out: NDArray[np.int32],
    kinds: IntArray,
    sec_ids: IntArray,
    sections: FloatArray,
) -> bool:  # pragma: no cover (compiled)
    """One LIDAR scan by the planar cast, when it is exact; the beam directions in any case.

    Args:
        pnt: (3,) laser origin in the world [m].
        laser_xmat: (9,) laser orientation; beam angle a points along R · (cos a, sin a, 0).
        cos_a, sin_a: (n,) of the beam angles ``angle_min_rad + i·angle_increment_rad``.
        angle_min_rad, angle_increment_rad: the beam angles in the laser frame [rad].
        geom_ids, geom_types: candidate geoms and their types (see :func:`vertical_prism_sections`).
        geom_xpos, geom_xmat, geom_size, geom_rbound: MjData/MjModel arrays of all geoms.
        range_max_m: ``mj_multiRay``'s cutoff; farther hits are reported as -1 [m].
        vec_out: (n, 3) written: the beams' world directions (for ``mj_multiRay`` if it must run).
        dist_out, id_out: (n,) written when True is returned: distance and geom id, -1 for none.
        kinds, sec_ids, sections: scratch of at least ``len(geom_ids)`` sections.

    Returns:
        True if the scan was cast; False if the laser is tilted (its x-y plane more than
        ``VERTICAL_TOL`` off horizontal), a pose is not finite, or a geom is not a vertical prism
        exactly cast here.
    """
    fan_directions(laser_xmat, cos_a, sin_a, vec_out)
    if not (abs(laser_xmat[6]) <= VERTICAL_TOL and abs(laser_xmat[7]) <= VERTICAL_TOL):
        return False
    yaw = math.atan2(laser_xmat[3], laser_xmat[0])
    if not (math.isfinite(yaw) and math.isfinite(pnt[0]) and math.isfinite(pnt[1])):
        return False
    n_sections = vertical_prism_sections(
        pnt,
        geom_ids,
        geom_types,
        geom_xpos,
        geom_xmat,
        geom_size,
        geom_rbound,
        range_max_m,
        kinds,
        sec_ids,
        sections,
    )
    if n_sections < 0:
        return False
    cast_fan(
        pnt[:2],
        vec_out[:, :2],
        yaw + angle_min_rad,
        angle_increment_rad,
        kinds,
        sec_ids,
        sections,
        n_sections,
        range_max_m,
        dist_out,
        id_out,
    )
    return True
