"""Compiled per-beam loops of :mod:`loadshare.sim.lidar_errors` (the formulas are documented there)."""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.arrays import FloatArray
from loadshare.sim._planar_raycast_kernels import VERTICAL_TOL, cast_fan, vertical_prism_sections


@numba.njit(cache=True, nogil=True)
def single_beams(
    true_m: FloatArray,
    geom: NDArray[np.int32],
    bias_m: FloatArray,
    reflectance: FloatArray,
    min_power_range_m: float,
    ranges_out: FloatArray,
    signal_out: FloatArray,
) -> None:  # pragma: no cover (compiled)
    """Per beam: range + the hit geom's bias, and the echo signal ρ / d² (0 where nothing hit)."""
    for i in range(true_m.size):
        d = true_m[i]
        if d >= 0.0:
            g = geom[i]
            ranges_out[i] = d + bias_m[g]
            dd = max(d, min_power_range_m)
            signal_out[i] = reflectance[g] / (dd * dd)
        else:
            ranges_out[i] = d
            signal_out[i] = 0.0


@numba.njit(cache=True, nogil=True)
def finish_beams(
    true_m: FloatArray,
    ranges_m: FloatArray,
    signal: FloatArray,
    noise: FloatArray,
    uniform: FloatArray,
    sigma0_m: float,
    sigma_per_m: float,
    range_min_m: float,
    range_max_m: float,
    resolution_m: float,
    p0: float,
    weak_exponent_half: float,
    out: FloatArray,
) -> None:  # pragma: no cover (compiled)
    """Per beam: return test, noise, clipping, quantisation, dropout, REP 117 values.

    ``noise`` holds standard normal draws (empty: no noise), ``uniform`` draws in [0, 1) (empty:
    no dropouts); ``weak_exponent_half`` is n / 2 of the weak-echo term, 0 for none.
    """
    r_max2 = range_max_m * range_max_m
    hi = math.nextafter(range_max_m, 0.0)
    k_min = 0.0
    k_max = 0.0
    if resolution_m > 0.0:
        k_min = math.ceil(range_min_m / resolution_m - 1e-9)
        k_max = math.ceil(range_max_m / resolution_m - 1e-9) - 1.0
    has_noise = noise.size > 0
    has_drop = uniform.size > 0
    for i in range(true_m.size):
        d = true_m[i]
        s = signal[i]
        if 0.0 <= d < range_min_m:  # too close (REP 117: -Inf), whatever the echo
            out[i] = -math.inf
            continue
        if s * r_max2 <= 1.0:  # no echo above the threshold: no return
            out[i] = math.inf
            continue
        if has_drop:
            p = p0
            if weak_exponent_half > 0.0:
                q = 1.0 / (r_max2 * s)
                p = p0 + (1.0 - p0) * q**weak_exponent_half
            if uniform[i] < p:
                out[i] = math.inf
                continue
        r = ranges_m[i]
        if has_noise:
            r = r + (sigma0_m + sigma_per_m * max(r, 0.0)) * noise[i]
        r = min(max(r, range_min_m), hi)
        if resolution_m > 0.0:
            r = min(max(float(round(r / resolution_m)), k_min), k_max) * resolution_m
        out[i] = r


@numba.njit(cache=True, nogil=True)
def edge_mask(geom: NDArray[np.int32]) -> NDArray[np.bool_]:  # pragma: no cover (compiled)
    """(n,) True for the beams whose neighbour hit another geom (or nothing) while one of the two
    hit something."""
    n = geom.size
    mark = np.zeros(n, dtype=np.bool_)
    for i in range(n - 1):
        a, b = geom[i], geom[i + 1]
        if a != b and (a >= 0 or b >= 0):
            mark[i] = True
            mark[i + 1] = True
    return mark


@numba.njit(cache=True, nogil=True)
def blend_beam(
    dist_m: FloatArray,
    geom: NDArray[np.int32],
    bias_m: FloatArray,
    reflectance: FloatArray,
    min_power_range_m: float,
) -> tuple[float, float]:  # pragma: no cover (compiled)
    """(range, signal) of one beam from its sub-rays: Σ w (d + b) / Σ w with w = ρ / d², and
    mean w; (-1, 0) when no sub-ray hit."""
    total = 0.0
    weighted = 0.0
    for j in range(dist_m.size):
        d = dist_m[j]
        if d < 0.0:
            continue
        g = geom[j]
        dd = max(d, min_power_range_m)
        w = reflectance[g] / (dd * dd)
        total += w
        weighted += w * (d + bias_m[g])
    if total <= 0.0:
        return -1.0, 0.0
    return weighted / total, total / dist_m.size


@numba.njit(cache=True, nogil=True)
def blend_rows(
    dist_m: FloatArray,
    geom: NDArray[np.int32],
    beams: NDArray[np.int64],
    hit_geom: NDArray[np.int32],
    bias_m: FloatArray,
    reflectance: FloatArray,
    min_power_range_m: float,
    ranges_io: FloatArray,
    signal_io: FloatArray,
) -> None:  # pragma: no cover (compiled)
    """Row r of ``dist_m``/``geom`` (m, K) holds the sub-rays of beam ``beams[r]``: blend the beams
    whose footprint leaves their own geom, in place."""
    for r in range(beams.size):
        i = beams[r]
        straddles = False
        for j in range(dist_m.shape[1]):
            if geom[r, j] != hit_geom[i]:
                straddles = True
        if straddles:
            ranges_io[i], signal_io[i] = blend_beam(
                dist_m[r], geom[r], bias_m, reflectance, min_power_range_m
            )


@numba.njit(cache=True, nogil=True)
def mix_planar(
    pnt: FloatArray,
    laser_xmat: FloatArray,
    angles_rad: FloatArray,
    offsets_rad: FloatArray,
    geom_ids: NDArray[np.int64],
    geom_types: NDArray[np.int64],
    geom_xpos: FloatArray,
    geom_xmat: FloatArray,
    geom_size: FloatArray,
    geom_rbound: FloatArray,
    range_max_m: float,
    hit_geom: NDArray[np.int32],
    bias_m: FloatArray,
    reflectance: FloatArray,
    min_power_range_m: float,
    kinds: NDArray[np.int64],
    sec_ids: NDArray[np.int64],
    sections: FloatArray,
    ranges_io: FloatArray,
    signal_io: FloatArray,
) -> bool:  # pragma: no cover (compiled)
    """Mixed pixels by the planar cast: each edge beam's sub-rays cast as a small fan against the
    scan plane's cross-sections and blended, in place. False (nothing changed) when the planar
    cast is not exact here (see :func:`loadshare.sim._planar_raycast_kernels.cast_lidar_planar`)."""
    if not (abs(laser_xmat[6]) <= VERTICAL_TOL and abs(laser_xmat[7]) <= VERTICAL_TOL):
        return False
    yaw = math.atan2(laser_xmat[3], laser_xmat[0])
    n_sections = vertical_prism_sections(
        pnt, geom_ids, geom_types, geom_xpos, geom_xmat, geom_size, geom_rbound, range_max_m,
        kinds, sec_ids, sections,
    )
    if n_sections < 0:
        return False
    k = offsets_rad.size
    step = offsets_rad[1] - offsets_rad[0] if k > 1 else 1.0
    dirs = np.empty((k, 2))
    dist = np.empty(k)
    ids = np.empty(k, dtype=np.int32)
    edges = edge_mask(hit_geom)
    for i in range(hit_geom.size):
        if not edges[i]:
            continue
        a0 = yaw + angles_rad[i] + offsets_rad[0]
        for j in range(k):
            a = yaw + angles_rad[i] + offsets_rad[j]
            dirs[j, 0] = math.cos(a)
            dirs[j, 1] = math.sin(a)
        cast_fan(pnt[:2], dirs, a0, step, kinds, sec_ids, sections, n_sections, range_max_m,
                 dist, ids)
        straddles = False
        for j in range(k):
            if ids[j] != hit_geom[i]:
                straddles = True
        if straddles:
            ranges_io[i], signal_io[i] = blend_beam(dist, ids, bias_m, reflectance,
                                                   min_power_range_m)
    return True
