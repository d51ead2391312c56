"""Compiled loops of :mod:`loadshare.safety.scan_points` (numba)."""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare.obstacles._memory_kernels import valid_and_smoothed


@numba.njit(cache=True, nogil=True, error_model="numpy")
def paint_expected(expected: np.ndarray, known: np.ndarray, lx: float, ly: float, lyaw: float,
                   angle_min: float, angle_inc: float, cell_reach: float,
                   max_spread: int) -> None:  # pragma: no cover
    """``expected_ranges``: per remembered point, its range painted (min) over the beams within a cell."""
    n = expected.size
    two_pi = 2.0 * math.pi
    inc = abs(angle_inc)
    for i in range(known.shape[0]):
        rx = known[i, 0] - lx
        ry = known[i, 1] - ly
        rho = math.hypot(rx, ry)
        bearing = (math.atan2(ry, rx) - lyaw + math.pi) % two_pi - math.pi
        centre = int(np.rint((bearing - angle_min) / angle_inc))
        spread = int(min(math.ceil(math.atan2(cell_reach, max(rho, 1e-3)) / inc), max_spread))
        lo = min(max(centre - spread, 0), n)
        hi = min(max(centre + spread + 1, 0), n)
        for k in range(lo, hi):
            if rho < expected[k]:
                expected[k] = rho


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fuse_ranges(r: np.ndarray, valid: np.ndarray, rs: np.ndarray, angles: np.ndarray,
                prev_points: np.ndarray, lx: float, ly: float, lyaw: float, increment: float,
                edge_m: float, gate_m: float, alpha: float, alpha_close: float
                ) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """``ScanFusion.fuse``: the fused ranges and their points in odom (the valid beams')."""
    n = r.size
    predicted = np.full(n, np.nan)
    m = prev_points.shape[0]
    if m >= 2:
        two_pi = 2.0 * math.pi
        bearing = np.empty(m)
        rho = np.empty(m)
        for i in range(m):
            rx = prev_points[i, 0] - lx
            ry = prev_points[i, 1] - ly
            rho[i] = math.hypot(rx, ry)
            bearing[i] = (math.atan2(ry, rx) - lyaw + math.pi) % two_pi - math.pi
        order = np.argsort(bearing, kind="mergesort")
        b = bearing[order]
        rr = rho[order]
        j = np.searchsorted(b, angles)  # b[j-1] <= angle < b[j]
        for q in range(n):
            jq = j[q]
            if not (jq > 0 and jq < m):
                continue
            j0 = jq - 1
            j1 = jq
            gap = b[j1] - b[j0]
            # one surface: neighbours a few beams apart and close in range
            if gap <= 3.0 * increment and abs(rr[j1] - rr[j0]) <= edge_m:
                w = (angles[q] - b[j0]) / gap if gap > 0.0 else 0.0
                predicted[q] = rr[j0] + w * (rr[j1] - rr[j0])
    out = r.copy()
    n_valid = 0
    for q in range(n):
        if not valid[q]:
            continue
        n_valid += 1
        innovation = rs[q] - predicted[q]
        if abs(innovation) <= gate_m:
            gain = alpha_close if innovation < 0.0 else alpha
            out[q] = predicted[q] + gain * innovation
        else:
            out[q] = rs[q]
    points = np.empty((n_valid, 2))
    k = 0
    for q in range(n):
        if valid[q]:
            a = angles[q] + lyaw
            points[k, 0] = lx + out[q] * math.cos(a)
            points[k, 1] = ly + out[q] * math.sin(a)
            k += 1
    return out, points


@numba.njit(cache=True, nogil=True, error_model="numpy")
def novel_points(r: np.ndarray, range_min: float, range_max: float, half_window: int,
                 edge_m: float, angle_min: float, angle_inc: float, lx: float, ly: float,
                 lyaw: float, known: np.ndarray, cell_reach: float, max_spread: int,
                 margin_m: float) -> np.ndarray:  # pragma: no cover
    """``novel_scan_points`` in one call: the valid beams (finite, within [range_min, range_max)),
    their ranges smoothed (``half_window`` > 0), the memory's range along each beam
    (:func:`paint_expected`), and the points in odom of the beams shorter than it by more than
    ``margin_m``; the floats of the numpy code it replaced (``tests/reference/scan_points.py``)."""
    n = r.size
    valid, rs = valid_and_smoothed(r, range_min, range_max, half_window, edge_m)
    if not valid.any():
        return np.zeros((0, 2))
    expected = np.full(n, np.inf)
    if known.shape[0] > 0:
        paint_expected(expected, known, lx, ly, lyaw, angle_min, angle_inc, cell_reach, max_spread)
    k = 0
    for i in range(n):
        if valid[i] and rs[i] < expected[i] - margin_m:
            k += 1
    out = np.empty((k, 2))
    q = 0
    for i in range(n):
        if valid[i] and rs[i] < expected[i] - margin_m:
            a = angle_min + angle_inc * i + lyaw
            out[q, 0] = lx + rs[i] * math.cos(a)
            out[q, 1] = ly + rs[i] * math.sin(a)
            q += 1
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fuse_scan(r: np.ndarray, range_min: float, range_max: float, half_window: int, edge_m: float,
              angle_min: float, angle_inc: float, prev_points: np.ndarray, lx: float, ly: float,
              lyaw: float, gate_m: float, alpha: float, alpha_close: float
              ) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """``ScanFusion.fuse`` in one call: the valid beams, their smoothed ranges, the beam angles and
    :func:`fuse_ranges`; the floats of the numpy glue it replaced (``tests/reference/scan_points.py``)."""
    n = r.size
    valid, rs = valid_and_smoothed(r, range_min, range_max, half_window, edge_m)
    angles = np.empty(n)
    for i in range(n):
        angles[i] = angle_min + angle_inc * i
    return fuse_ranges(r, valid, rs, angles, prev_points, lx, ly, lyaw, abs(angle_inc), edge_m,
                       gate_m, alpha, alpha_close)
