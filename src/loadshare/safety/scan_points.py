"""Noise-robust obstacle points for the safety filter (issue 12): fused memory plus what is new.

The filter proves a braking distance against every point it is given, so a point that reads short
costs margin directly: with the UST-10LX's noise (σ up to 4 cm a beam) and hundreds of beams on a
wall, the shortest raw reading of every scan is several σ short, and between two walls 15 cm away
the budget to ``d_stop`` vanishes. Taking the *minimum* of noisy samples is the problem; taking a
fused estimate is the answer, as long as a new obstacle is not hidden by the fusion's memory.

The points are therefore

* the **fused memory**: the odom-frame obstacle memory (:class:`~loadshare.obstacles.memory.
  ObstacleMemory`), whose occupied cells hold the running mean of edge-preserving smoothed hits
  over scans (a cell counts from two hits net of misses, so a lone noise tail never enters), and
* the **novel hits of the fresh scan**: a beam whose smoothed range is shorter, by more than
  ``novelty_margin_m``, than what the memory explains along it (the nearest remembered point within
  a cell diagonal of the beam), or along which the memory holds nothing. Such a beam sees something
  the memory does not yet hold (an obstacle that appeared, a thin pole coming into view), so its
  point enters the filter within the scan that first sees it.

The margin is a few σ of a *smoothed* range (the mean of up to ``2·beam_window + 1`` beams), so
noise does not pass for novelty, and small against the 5 cm memory cell, so an obstacle is missed
for at most the two scans the memory needs to confirm it only when it stands within the margin in
front of a surface that was already there.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from loadshare.io_types import FloatArray, ScanInput
from loadshare.safety._scan_points_kernels import fuse_scan, novel_points, paint_expected

_CELL_REACH_M = 0.04  # [m] a remembered point stands for its 5 cm cell: about half its diagonal
_MAX_SPREAD_BEAMS = 64  # [beams] cap of the angular spread of one remembered point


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
    # a compiled loop over the remembered points: range and bearing from the laser, the nearest
    # beam, and the beams within the angle a cell (_CELL_REACH_M) subtends at that range
    paint_expected(expected, np.ascontiguousarray(known_points_odom, dtype=np.float64),
                   float(pose_laser_odom[0]), float(pose_laser_odom[1]), float(pose_laser_odom[2]),
                   float(angle_min_rad), float(angle_increment_rad), _CELL_REACH_M, _MAX_SPREAD_BEAMS)
    return expected


def novel_scan_points(
    scan: ScanInput,
    pose_laser_odom: FloatArray,
    known_points_odom: FloatArray,
    half_window: int,
    edge_m: float,
    margin_m: float,
) -> FloatArray:
    """The smoothed hits of a scan that the memory does not explain (odom) [m].

    Args:
        scan: the LaserScan (REP 117 values).
        pose_laser_odom: (3,) the laser's (x, y, yaw) in odom when the scan was taken.
        known_points_odom: (M, 2) the fused memory's points in odom [m].
        half_window: beams on each side of the edge-preserving smoothing (memory's ``beam_window``).
        edge_m: neighbours farther than this from the window's median are not averaged [m].
        margin_m: a hit counts as novel when it is this much shorter than the memory's range [m].

    Returns:
        (K, 2) points in odom [m].
    """
    # one compiled call: the valid beams, their smoothed ranges, the memory's range along each beam
    # (expected_ranges) and the points of the beams shorter than it by more than margin_m
    return novel_points(
        np.ascontiguousarray(np.asarray(scan.ranges_m, dtype=np.float64).ravel()),
        float(scan.range_min_m), float(scan.range_max_m), int(half_window), float(edge_m),
        float(scan.angle_min_rad), float(scan.angle_increment_rad), float(pose_laser_odom[0]),
        float(pose_laser_odom[1]), float(pose_laser_odom[2]),
        np.ascontiguousarray(known_points_odom, dtype=np.float64).reshape(-1, 2), _CELL_REACH_M,
        _MAX_SPREAD_BEAMS, float(margin_m))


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
        # A compiled call: the valid beams, their smoothed ranges and angles; the previous fused
        # points seen from the new laser pose, sorted by bearing, interpolated between neighbours
        # of one surface (a few beams apart, within edge_m in range) to the predicted range of
        # each beam; then the gated update.
        out, self._points_odom = fuse_scan(
            np.ascontiguousarray(np.asarray(scan.ranges_m, dtype=np.float64).ravel()),
            float(scan.range_min_m), float(scan.range_max_m), int(self.half_window),
            float(self.edge_m), float(scan.angle_min_rad), float(scan.angle_increment_rad),
            self._points_odom, float(pose_laser_odom[0]), float(pose_laser_odom[1]),
            float(pose_laser_odom[2]), float(self.gate_m), float(self.alpha),
            float(self.alpha_close))
        return dataclasses.replace(scan, ranges_m=out)
