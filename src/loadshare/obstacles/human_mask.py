"""Mask the human partner out of the obstacle points, with a fail-safe.

The LIDAR sees the partner's legs at the far end of the board. Where they stand follows from the arm
kinematics and the board length: the ``board_end`` frame, plus the body's stand-off along the board.
Points within a radius of that position are dropped so the partner never repels the robot. Without
a valid kinematic estimate nothing is masked (the partner then counts as an obstacle, which is safe).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.io_types import FloatArray
from loadshare.obstacles._human_mask_kernels import farther_than


def human_position_odom(pose_odom: ArrayLike, T_base_board_end: ArrayLike | None,
                        offset_m: float = 0.0) -> FloatArray | None:
    """Where the human stands, from the base pose and the ``board_end`` frame.

    Args:
        pose_odom: (3,) base pose (x, y, yaw) in ``odom`` [m, m, rad].
        T_base_board_end: (4, 4) pose of ``board_end`` in ``base_link`` (arm kinematics), or None.
        offset_m: the body centre lies this far beyond ``board_end`` along the board's x axis [m].

    Returns:
        (2,) position in ``odom`` [m], or None when the inputs are missing or not finite.
    """
    if T_base_board_end is None:
        return None
    pose = np.asarray(pose_odom, dtype=np.float64)
    T = np.asarray(T_base_board_end, dtype=np.float64)
    if pose.shape != (3,) or T.shape != (4, 4):
        return None
    x, y, yaw = pose.tolist()
    # a finite sum has finite terms (an infinite one may be an overflow: then the full check)
    if not math.isfinite(x + y + yaw + float(T.sum())) and not (
            np.all(np.isfinite(pose)) and np.all(np.isfinite(T))):
        return None
    (ax, _, _, tx), (ay, _, _, ty) = T[:2].tolist()
    n = math.hypot(ax, ay)
    if n > 1e-9:
        px, py = tx + offset_m * ax / n, ty + offset_m * ay / n
    else:
        px, py = tx + 0.0, ty + 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * px - s * py, y + s * px + c * py])


def human_keep_mask(points_odom: ArrayLike, human_xy_odom: ArrayLike | None, radius_m: float) -> NDArray[np.bool_]:
    """True for every point to keep: farther than ``radius_m`` from the human (all True without one).

    Args:
        points_odom: (N, 2) obstacle points [m].
        human_xy_odom: (2,) human position [m], or None (no kinematics: keep everything).
        radius_m: mask radius [m].
    """
    pts = np.asarray(points_odom, dtype=np.float64).reshape(-1, 2)
    partner = masked_partner(human_xy_odom, radius_m)
    if partner is None:
        return np.ones(len(pts), dtype=bool)
    return farther_than(np.ascontiguousarray(pts), partner[0], partner[1], float(radius_m))


def masked_partner(human_xy_odom: ArrayLike | None, radius_m: float) -> tuple[float, float] | None:
    """The partner's (x, y) [m] when :func:`human_keep_mask` masks anyone: a finite (2,) position
    and a finite radius > 0; None otherwise (everything is kept)."""
    if human_xy_odom is None:
        return None
    h = np.asarray(human_xy_odom, dtype=np.float64).ravel()
    if h.shape != (2,) or not math.isfinite(radius_m) or radius_m <= 0.0:
        return None
    hx, hy = h.tolist()
    if not (math.isfinite(hx) and math.isfinite(hy)):
        return None
    return hx, hy


def human_keep_mask_checked(points: FloatArray, hx: float, hy: float,
                            radius_m: float) -> NDArray[np.bool_]:
    """:func:`human_keep_mask` for inputs it would accept unchanged: a C-contiguous float64 (N, 2)
    array, a finite human position (hx, hy) and a finite radius > 0 (the controller's hot path;
    nothing is checked again)."""
    return farther_than(points, hx, hy, radius_m)


def mask_human(points_odom: ArrayLike, board_end_xy_odom: ArrayLike | None, radius_m: float, *,
               board_axis_xy_odom: ArrayLike | None = None, offset_m: float = 0.0) -> FloatArray:
    """The obstacle points without the human partner.

    Args:
        points_odom: (N, 2) obstacle points [m].
        board_end_xy_odom: (2,) ``board_end`` position in ``odom`` [m], or None (no kinematics:
            nothing is removed).
        radius_m: mask radius around the human [m].
        board_axis_xy_odom: (2,) direction of the board toward the human, for ``offset_m``.
        offset_m: the mask centre lies this far beyond ``board_end`` along the board [m].

    Returns:
        (M, 2) the kept points, in their original order.
    """
    pts = np.asarray(points_odom, dtype=np.float64).reshape(-1, 2)
    centre: FloatArray | None = None
    if board_end_xy_odom is not None:
        centre = np.asarray(board_end_xy_odom, dtype=np.float64).ravel().copy()
        if board_axis_xy_odom is not None and offset_m != 0.0 and centre.shape == (2,):
            axis = np.asarray(board_axis_xy_odom, dtype=np.float64).ravel()
            n = float(np.hypot(axis[0], axis[1])) if axis.shape == (2,) else 0.0
            if n > 1e-9 and math.isfinite(n):
                centre = centre + offset_m * axis / n
    return pts[human_keep_mask(pts, centre, radius_m)]
