"""Reference: :func:`loadshare.safety.backup.backup_clearance` as it was before its compiled loop
(issue 16). Kept to check the compiled verification against it on seeded random inputs.
"""


from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.footprint import rectangle_sd_local
from loadshare.io_types import FloatArray
from loadshare.safety._backup_kernels import maneuver_poses

_MAX_STEPS = 400  # braking periods simulated at most (4 s at 100 Hz: more than any stop needs)
_COARSE_SAMPLES = 6  # poses every point is checked at
_MAX_SAMPLES = 64  # poses the doubtful points are checked at (the sweep margin grows beyond)


def backup_poses(twist: FloatArray, dt_s: float, hold_s: float, decel: float,
                 yaw_decel: float) -> tuple[FloatArray, FloatArray]:
    """Poses of the braking maneuver of ``twist``, relative to the present base pose.

    Args:
        twist: (3,) command (vx, vy, wz) in ``base_link`` [m/s, m/s, rad/s].
        dt_s: control period [s] (each braking step lasts this long).
        hold_s: time the command is held before braking starts [s].
        decel: linear deceleration along the velocity's direction [m/s²].
        yaw_decel: yaw deceleration [rad/s²].

    Returns:
        (poses (n, 3) of (x, y, yaw) at the end of each step, starting with the present (0, 0, 0);
        swept length (n,) [m/m of lever]: cumulative ``|v| t`` and ``|wz| t`` pairs as (n, 2)).
    """
    # Exact displacement in the frame at the start of each step for a constant twist:
    # ∫ R(ω t) dt over the step, i.e. (sin(ωT)/ω, (1 − cos(ωT))/ω), and (T, 0) for ω = 0 (a
    # compiled loop: the maneuver is a few hundred steps of scalar arithmetic).
    return maneuver_poses(float(twist[0]), float(twist[1]), float(twist[2]), float(dt_s),
                         float(hold_s), float(decel), float(yaw_decel), _MAX_STEPS)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _min_clearance(cos_yaw: FloatArray, sin_yaw: FloatArray, x: FloatArray, y: FloatArray,
                   points: FloatArray, hx: float, hy: float) -> FloatArray:  # pragma: no cover
    """(M,) smallest signed clearance over the K poses of the rectangle to each point [m].

    Per pose and point: the point in the rectangle's frame, then the signed distance of
    :mod:`loadshare.footprint`; the poses' cosines and sines come in computed by numpy.
    """
    k_poses = x.size
    m = points.shape[0]
    out = np.empty(m)
    for i in range(m):
        px = points[i, 0]
        py = points[i, 1]
        best = np.inf
        for k in range(k_poses):
            c = cos_yaw[k]
            s = sin_yaw[k]
            rx = px - x[k]
            ry = py - y[k]
            d = rectangle_sd_local(c * rx + s * ry, c * ry - s * rx, hx, hy)[0]
            if d < best or math.isnan(d):
                best = d
                if math.isnan(d):
                    break
        out[i] = best
    return out


def _clearance_at(poses: FloatArray, points: FloatArray, hx: float, hy: float) -> FloatArray:
    """(M,) smallest signed clearance of the rectangle over the poses to each point [m].

    For each pose and point: the point in the rectangle's frame, then the signed distance
    (:mod:`loadshare.footprint`'s formula); a compiled loop, minimum over the poses.
    """
    return _min_clearance(np.cos(poses[:, 2]), np.sin(poses[:, 2]),
                          np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
                          np.ascontiguousarray(points, dtype=np.float64), float(hx), float(hy))


def _samples(swept: FloatArray, count: int) -> tuple[NDArray[np.intp], float]:
    """Indices of about ``count`` poses evenly spaced in swept length, and the sweep margin.

    Repeated indices (a maneuver that sweeps little) are harmless: they only repeat a check.
    """
    n = swept.size
    if n <= count:
        idx: NDArray[np.intp] = np.arange(n)
    else:
        idx = np.searchsorted(swept, np.linspace(0.0, float(swept[-1]), count)).clip(0, n - 1)
        idx[-1] = n - 1
    margin = 0.5 * float(np.max(np.diff(swept[idx]))) if idx.size > 1 else 0.0
    return idx, margin


def backup_clearance(twist: FloatArray, points: FloatArray, half_extents_m: tuple[float, float],
                     dt_s: float, hold_s: float, decel: float, yaw_decel: float,
                     center_xy_m: tuple[float, float] = (0.0, 0.0), yaw_rad: float = 0.0,
                     threshold_m: float | None = None) -> float:
    """A lower bound of the clearance of a rectangle to ``points`` over the braking maneuver [m].

    Every point is checked at a few poses evenly spaced in swept length; the points whose bound then
    falls below ``threshold_m`` (all points when it is None) are checked again at every pose, so
    the answer is tight where it matters and cheap elsewhere.

    Args:
        twist: (3,) command in ``base_link`` [m/s, m/s, rad/s].
        points: (M, 2) obstacle points in the present ``base_link`` [m] (static).
        half_extents_m: rectangle half-extents [m].
        dt_s, hold_s, decel, yaw_decel: see :func:`backup_poses`.
        center_xy_m, yaw_rad: the rectangle's pose in ``base_link`` (default: the footprint).
        threshold_m: only bounds below this need to be exact (a pass/fail test).

    Returns:
        The bound (inf without points); when ``threshold_m`` is given, any value ≥ it means "safe".
    """
    if points.shape[0] == 0:
        return math.inf
    poses, sweep = backup_poses(twist, dt_s, hold_s, decel, yaw_decel)
    base_path = poses[:, :2]
    hx, hy = half_extents_m
    radius = math.hypot(*center_xy_m) + math.hypot(hx, hy)
    if center_xy_m != (0.0, 0.0) or yaw_rad != 0.0:
        # Pose of the rectangle along the maneuver: base pose composed with the fixed offset.
        cb, sb = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        poses = np.column_stack([poses[:, 0] + cb * center_xy_m[0] - sb * center_xy_m[1],
                                 poses[:, 1] + sb * center_xy_m[0] + cb * center_xy_m[1],
                                 poses[:, 2] + yaw_rad])
    if threshold_m is not None:
        # The rectangle stays inside the circle of ``radius`` about the base origin, which moves
        # only with the linear part: points farther than radius + threshold from that path (less
        # its sampling margin) are safe whatever the rotation — spinning in place skips them all.
        idx_c, margin_c = _samples(sweep[:, 0], _COARSE_SAMPLES)
        centre = base_path[idx_c]
        dx = points[None, :, 0] - centre[:, 0:1]
        dy = points[None, :, 1] - centre[:, 1:2]
        reach = radius + threshold_m + margin_c
        points = points[np.min(dx * dx + dy * dy, axis=0) < reach * reach]
        if points.shape[0] == 0:
            return math.inf
    swept = sweep[:, 0] + radius * sweep[:, 1]
    idx, margin = _samples(swept, _COARSE_SAMPLES)
    coarse = _clearance_at(poses[idx], points, hx, hy) - margin
    if idx.size == swept.size:
        return float(coarse.min())
    limit = -math.inf if threshold_m is None else threshold_m
    doubtful = coarse < (math.inf if threshold_m is None else limit)
    if not doubtful.any():
        return float(coarse.min())
    idx_fine, margin_fine = _samples(swept, _MAX_SAMPLES)
    fine = _clearance_at(poses[idx_fine], points[doubtful], hx, hy) - margin_fine
    return min(float(fine.min()), float(coarse[~doubtful].min()) if (~doubtful).any() else math.inf)


def brake_once(twist: FloatArray, dt_s: float, decel: float, yaw_decel: float) -> FloatArray:
    """The command one period later on the braking maneuver of ``twist`` (its first braking step)."""
    out = np.array(twist, dtype=np.float64)
    v = math.hypot(out[0], out[1])
    if v > 0.0:
        out[:2] *= max(v - decel * dt_s, 0.0) / v
    w = abs(out[2])
    if w > 0.0:
        out[2] *= max(w - yaw_decel * dt_s, 0.0) / w
    return out
