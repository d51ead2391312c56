"""Compiled (numba) loops of :mod:`loadshare.safety.backup`: the poses of a braking maneuver and its
clearance bound.

The kernels perform, element by element and in the same order, the operations of the numpy code they
replaced (kept in ``tests/reference/safety_backup.py``), so the results are equal to the bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare._exact_math_kernels import hypot
from loadshare.footprint import rectangle_sd_local
from loadshare.io_types import FloatArray


@numba.njit(cache=True, nogil=True, error_model="numpy")
def brake_step(x: float, y: float, w: float, dt_s: float, decel: float,
               yaw_decel: float) -> tuple[float, float, float]:  # pragma: no cover (compiled)
    """:func:`~loadshare.safety.backup.brake_once` of (x, y, w): the linear speed falls by
    ``decel·dt`` along its direction, the yaw rate by ``yaw_decel·dt``, neither below zero
    (CPython's ``math.hypot``, :mod:`loadshare._exact_math_kernels`)."""
    v = hypot(x, y)
    if v > 0.0:
        f = max(v - decel * dt_s, 0.0) / v
        x, y = x * f, y * f
    a = abs(w)
    if a > 0.0:
        w *= max(a - yaw_decel * dt_s, 0.0) / a
    return x, y, w


@numba.njit(cache=True, nogil=True, error_model="numpy")
def maneuver_poses(vx0: float, vy0: float, wz0: float, dt_s: float, hold_s: float, decel: float,
                  yaw_decel: float, max_steps: int
                  ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """Poses (n+2, 3) and swept lengths (n+2, 2) of the braking maneuver (see ``backup_poses``)."""
    v = math.hypot(vx0, vy0)
    w = abs(wz0)
    n_v = v / (decel * dt_s)
    n_w = w / (yaw_decel * dt_s)
    n = min(max_steps, math.ceil(max(n_v, n_w, 0.0)))
    poses = np.zeros((n + 2, 3))
    sweep = np.zeros((n + 2, 2))
    theta = 0.0
    x = 0.0
    y = 0.0
    lin = 0.0
    ang = 0.0
    for j in range(n + 1):
        jf = float(j)
        scale_v = max(1.0 - jf / n_v, 0.0) if n_v > 0.0 else 0.0
        scale_w = max(1.0 - jf / n_w, 0.0) if n_w > 0.0 else 0.0
        duration = hold_s if j == 0 else dt_s
        vx = vx0 * scale_v
        vy = vy0 * scale_v
        wz = wz0 * scale_w
        dtheta = wz * duration
        if abs(wz) > 1e-12:
            s1 = math.sin(dtheta) / wz
            c1 = (1.0 - math.cos(dtheta)) / wz
        else:
            s1 = duration
            c1 = 0.0
        dx_local = s1 * vx - c1 * vy
        dy_local = c1 * vx + s1 * vy
        c = math.cos(theta)
        s = math.sin(theta)
        theta += dtheta
        lin += math.hypot(vx, vy) * duration
        ang += abs(dtheta)
        x += c * dx_local - s * dy_local
        y += s * dx_local + c * dy_local
        poses[j + 1, 0] = x
        poses[j + 1, 1] = y
        poses[j + 1, 2] = theta
        sweep[j + 1, 0] = lin
        sweep[j + 1, 1] = ang
    return poses, sweep


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _samples(swept: FloatArray, count: int) -> tuple[NDArray[np.intp], float]:  # pragma: no cover
    """Indices of about ``count`` poses evenly spaced in swept length, and the sweep margin."""
    n = swept.size
    if n <= count:
        idx = np.arange(n)
    else:
        idx = np.empty(count, dtype=np.intp)
        stop = swept[n - 1]
        step = stop / (count - 1)  # np.linspace(0, stop, count)
        for k in range(count):
            v = stop if k == count - 1 else (float(k) * step if step != 0.0 else float(k) / (count - 1) * stop) + 0.0
            lo, hi = 0, n  # np.searchsorted(swept, v), side "left"
            while lo < hi:
                mid = (lo + hi) // 2
                if swept[mid] < v:
                    lo = mid + 1
                else:
                    hi = mid
            idx[k] = min(max(lo, 0), n - 1)
        idx[count - 1] = n - 1
    margin = 0.0
    if idx.size > 1:
        best = -np.inf
        for k in range(1, idx.size):
            gap = swept[idx[k]] - swept[idx[k - 1]]
            if gap > best or math.isnan(gap):
                best = gap
        margin = 0.5 * best
    return idx, margin


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _min_clearance_at(poses: FloatArray, idx: NDArray[np.intp], points: FloatArray,
                      use: NDArray[np.bool_], hx: float, hy: float, margin: float,
                      out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[i]`` = smallest clearance of the rectangle over the poses ``idx`` to point i, − margin."""
    k_poses = idx.size
    cos_yaw = np.empty(k_poses)
    sin_yaw = np.empty(k_poses)
    for k in range(k_poses):
        cos_yaw[k] = math.cos(poses[idx[k], 2])
        sin_yaw[k] = math.sin(poses[idx[k], 2])
    for i in range(points.shape[0]):
        if not use[i]:
            continue
        px = points[i, 0]
        py = points[i, 1]
        best = np.inf
        for k in range(k_poses):
            c = cos_yaw[k]
            s = sin_yaw[k]
            rx = px - poses[idx[k], 0]
            ry = py - poses[idx[k], 1]
            d = rectangle_sd_local(c * rx + s * ry, c * ry - s * rx, hx, hy)[0]
            if d < best or math.isnan(d):
                best = d
                if math.isnan(d):
                    break
        out[i] = best - margin


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _nanmin(values: FloatArray, use: NDArray[np.bool_]) -> float:  # pragma: no cover (compiled)
    best = np.inf
    for i in range(values.size):
        if use[i] and (values[i] < best or math.isnan(values[i])):
            best = values[i]
            if math.isnan(best):
                break
    return best


@numba.njit(cache=True, nogil=True, error_model="numpy")
def clearance_bound(poses: FloatArray, sweep: FloatArray, points: FloatArray, hx: float, hy: float,
                    cx: float, cy: float, yaw: float, radius: float, has_threshold: bool,
                    threshold: float, coarse_samples: int, max_samples: int
                    ) -> float:  # pragma: no cover (compiled)
    """The bound of ``backup_clearance`` from the maneuver's poses (n, 3) and swept lengths (n, 2)."""
    m = points.shape[0]
    if m == 0:
        return math.inf
    n = poses.shape[0]
    use = np.ones(m, dtype=np.bool_)
    if has_threshold:
        # points farther than radius + threshold from the linear path (less its margin) are safe
        lin = np.ascontiguousarray(sweep[:, 0])
        idx_c, margin_c = _samples(lin, coarse_samples)
        reach = radius + threshold + margin_c
        reach2 = reach * reach
        any_use = False
        for i in range(m):
            best = np.inf
            for k in range(idx_c.size):
                dx = points[i, 0] - poses[idx_c[k], 0]
                dy = points[i, 1] - poses[idx_c[k], 1]
                d2 = dx * dx + dy * dy
                if d2 < best or math.isnan(d2):
                    best = d2
                    if math.isnan(d2):
                        break
            use[i] = best < reach2
            any_use = any_use or use[i]
        if not any_use:
            return math.inf
    body = poses
    if cx != 0.0 or cy != 0.0 or yaw != 0.0:
        # pose of the rectangle along the maneuver: base pose composed with the fixed offset
        body = np.empty((n, 3))
        for k in range(n):
            cb = math.cos(poses[k, 2])
            sb = math.sin(poses[k, 2])
            body[k, 0] = poses[k, 0] + cb * cx - sb * cy
            body[k, 1] = poses[k, 1] + sb * cx + cb * cy
            body[k, 2] = poses[k, 2] + yaw
    swept = np.empty(n)
    for k in range(n):
        swept[k] = sweep[k, 0] + radius * sweep[k, 1]
    idx, margin = _samples(swept, coarse_samples)
    coarse = np.full(m, np.inf)
    _min_clearance_at(body, idx, points, use, hx, hy, margin, coarse)
    if idx.size == n:
        return _nanmin(coarse, use)
    doubtful = np.zeros(m, dtype=np.bool_)
    rest = np.zeros(m, dtype=np.bool_)
    any_doubt = False
    limit = threshold if has_threshold else math.inf
    for i in range(m):
        if use[i]:
            doubtful[i] = coarse[i] < limit
            rest[i] = not doubtful[i]
            any_doubt = any_doubt or doubtful[i]
    if not any_doubt:
        return _nanmin(coarse, use)
    idx_fine, margin_fine = _samples(swept, max_samples)
    fine = np.full(m, np.inf)
    _min_clearance_at(body, idx_fine, points, doubtful, hx, hy, margin_fine, fine)
    return min(_nanmin(fine, doubtful), _nanmin(coarse, rest))
