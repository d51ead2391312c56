"""Reference: :func:`loadshare.safety.scan_points.expected_ranges` and :class:`ScanFusion` as they were
before their compiled loops (issue 16): numpy, with the old per-interval painting loop; and
:func:`novel_scan_points` as it was before it became one compiled call (session 14). Kept to check
the compiled ones against them.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from loadshare.io_types import FloatArray, ScanInput
from loadshare.obstacles.memory import smooth_ranges

_CELL_REACH_M = 0.04
_MAX_SPREAD_BEAMS = 64

@numba.njit(cache=True, nogil=True)
def paint_min(expected: np.ndarray, lo: np.ndarray, hi: np.ndarray, value: np.ndarray) -> None:  # pragma: no cover
    """``expected[lo[i]:hi[i]] = min(expected[lo[i]:hi[i]], value[i])`` for every i, in place."""
    for i in range(lo.size):
        v = value[i]
        for k in range(lo[i], hi[i]):
            if v < expected[k]:
                expected[k] = v


def expected_ranges(
    n_beams: int,
    angle_min_rad: float,
    angle_increment_rad: float,
    pose_laser_odom: FloatArray,
    known_points_odom: FloatArray,
) -> FloatArray:
    """Per beam, the range of the nearest remembered point the beam passes within a cell of.

    Args:
        n_beams: beams of the scan.
        angle_min_rad: angle of the first beam in the laser frame [rad].
        angle_increment_rad: angle between beams [rad] (> 0).
        pose_laser_odom: (3,) the laser's (x, y, yaw) in odom when the scan was taken.
        known_points_odom: (M, 2) remembered obstacle points in odom [m].

    Returns:
        (n_beams,) ranges [m]; +Inf where the memory holds nothing along the beam.
    """
    expected = np.full(n_beams, np.inf)
    if known_points_odom.shape[0] == 0 or n_beams == 0:
        return expected
    rel = known_points_odom - pose_laser_odom[:2]
    rho = np.hypot(rel[:, 0], rel[:, 1])
    bearing = (np.arctan2(rel[:, 1], rel[:, 0]) - pose_laser_odom[2] + math.pi) % (2 * math.pi) - math.pi
    centre = np.rint((bearing - angle_min_rad) / angle_increment_rad).astype(np.int64)
    spread = np.minimum(
        np.ceil(np.arctan2(_CELL_REACH_M, np.maximum(rho, 1e-3)) / abs(angle_increment_rad)),
        _MAX_SPREAD_BEAMS,
    ).astype(np.int64)
    lo = np.clip(centre - spread, 0, n_beams)
    hi = np.clip(centre + spread + 1, 0, n_beams)
    paint_min(expected, lo, hi, rho)  # min over each point's beam interval
    return expected


class ScanFusion:
    """Per-beam temporal fusion of one LIDAR's scans in odom (ego-motion compensated).

    The memory's cells average the hits that fall into them. With noisy beams that average is
    biased: the hits a few σ short of a wall spill into the cell in front of it, which then holds
    the mean of the short ones only (3 cm short at σ = 4 cm in the simulator). Fusing along each
    beam *before* the hits are binned removes the cause. The previous fused scan's points are seen
    from the new laser pose and interpolated in bearing (between neighbouring points of one
    surface only) to a predicted range ``r̂`` per beam; the fused range is::

        r_f = r̂ + α (r_s − r̂)   if |r_s − r̂| ≤ gate      (α = alpha_close when r_s < r̂)
        r_f = r_s               otherwise (a new surface, an edge, nothing predicted)

    with ``r_s`` the edge-preserving smoothed range. The gate makes the update symmetric for noise
    (unbiased) and lets anything that appears or moves by more than ``gate`` in through at once; the
    faster gain toward shorter ranges bounds the lag behind an approaching surface to about
    ``v·dt·(1 − α_close)/α_close``. At σ_s (the smoothed noise) the fused noise is
    ``σ_s·sqrt(α / (2 − α))``.

    Args:
        half_window: beams on each side of the smoothing (the memory's ``beam_window``).
        edge_m: smoothing edge threshold [m]; also the largest range step interpolated across.
        gate_m: largest innovation fused [m].
        alpha: gain of the update toward longer ranges [-] in (0, 1].
        alpha_close: gain toward shorter ranges [-] in (0, 1].
    """

    def __init__(self, half_window: int = 4, edge_m: float = 0.12, gate_m: float = 0.05,
                 alpha: float = 0.25, alpha_close: float = 0.5) -> None:
        self.half_window = half_window
        self.edge_m = edge_m
        self.gate_m = gate_m
        self.alpha = alpha
        self.alpha_close = alpha_close
        self._points_odom: FloatArray = np.zeros((0, 2))

    def reset(self) -> None:
        """Forget the previous scan."""
        self._points_odom = np.zeros((0, 2))

    def fuse(self, scan: ScanInput, pose_laser_odom: FloatArray) -> ScanInput:
        """The scan with its valid ranges replaced by the fused ones (others unchanged)."""
        r = np.asarray(scan.ranges_m, dtype=np.float64).ravel()
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(r) & (r >= scan.range_min_m) & (r < scan.range_max_m)
        rs = smooth_ranges(r, valid, self.half_window, self.edge_m)
        n = r.size
        angles = scan.angle_min_rad + scan.angle_increment_rad * np.arange(n)
        predicted = self._predict(angles, float(abs(scan.angle_increment_rad)), pose_laser_odom)
        innovation = rs - predicted
        with np.errstate(invalid="ignore"):
            gated = valid & (np.abs(innovation) <= self.gate_m)
        gain = np.where(innovation < 0.0, self.alpha_close, self.alpha)
        fused = np.where(gated, predicted + gain * np.where(gated, innovation, 0.0), rs)
        out = np.where(valid, fused, r)
        k = np.flatnonzero(valid)
        a = angles[k] + pose_laser_odom[2]
        self._points_odom = np.column_stack([pose_laser_odom[0] + out[k] * np.cos(a),
                                             pose_laser_odom[1] + out[k] * np.sin(a)])
        return dataclasses.replace(scan, ranges_m=out)

    def _predict(self, angles: FloatArray, increment: float, lp: FloatArray) -> FloatArray:
        """Range of the previous fused surface along each beam; NaN where there is none."""
        predicted = np.full(angles.size, np.nan)
        prev = self._points_odom
        if prev.shape[0] < 2:
            return predicted
        rel = prev - lp[:2]
        rho = np.hypot(rel[:, 0], rel[:, 1])
        bearing = (np.arctan2(rel[:, 1], rel[:, 0]) - lp[2] + math.pi) % (2 * math.pi) - math.pi
        order = np.argsort(bearing, kind="stable")
        b, r = bearing[order], rho[order]
        j = np.searchsorted(b, angles)  # b[j-1] <= angle < b[j]
        inside = (j > 0) & (j < b.size)
        j0, j1 = np.clip(j - 1, 0, b.size - 1), np.clip(j, 0, b.size - 1)
        gap = b[j1] - b[j0]
        # one surface: neighbours a few beams apart and close in range
        same = inside & (gap <= 3.0 * increment) & (np.abs(r[j1] - r[j0]) <= self.edge_m)
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(gap > 0.0, (angles - b[j0]) / gap, 0.0)
        predicted[same] = (r[j0] + w * (r[j1] - r[j0]))[same]
        return predicted


def novel_scan_points(
    scan: ScanInput,
    pose_laser_odom: FloatArray,
    known_points_odom: FloatArray,
    half_window: int,
    edge_m: float,
    margin_m: float,
) -> FloatArray:
    """The smoothed hits of a scan that the memory does not explain (odom) [m], in numpy."""
    r = np.asarray(scan.ranges_m, dtype=np.float64).ravel()
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= scan.range_min_m) & (r < scan.range_max_m)
    if not valid.any():
        return np.zeros((0, 2))
    rs = smooth_ranges(r, valid, half_window, edge_m)
    expected = expected_ranges(
        r.size, float(scan.angle_min_rad), float(scan.angle_increment_rad), pose_laser_odom,
        known_points_odom,
    )
    novel = valid & (rs < expected - margin_m)
    k = np.flatnonzero(novel)
    a = scan.angle_min_rad + scan.angle_increment_rad * k + pose_laser_odom[2]
    return np.column_stack(
        [pose_laser_odom[0] + rs[k] * np.cos(a), pose_laser_odom[1] + rs[k] * np.sin(a)]
    )
