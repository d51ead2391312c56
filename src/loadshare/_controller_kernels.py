"""Compiled (numba) loops of :mod:`loadshare.controller`: the same arithmetic as the Python they
replaced, in the same order (kept in ``tests/reference/controller_cover.py``), to the bit."""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._blas_kernels import planar_pose_of_product, points_in_frame
from loadshare._exact_math_kernels import hypot
from loadshare.io_types import FloatArray
from loadshare.obstacles._human_mask_kernels import farther_than


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cover_board_and_arm(points_odom: FloatArray, x: float, y: float, c: float, s: float,
                        T_base_grasp: FloatArray, T_grasp_board: FloatArray, length_m: float,
                        width_m: float, mount_x_m: float, mount_y_m: float, arm_half_width_m: float,
                        human_offset_m: float, mask_radius_m: float
                        ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """The filter's points in ``base_link`` without the partner's, and the board's and the arm's
    rectangles (2, 5) (the safety filter's ``SHAPE_*`` columns) at this cycle's grasp.

    Args:
        points_odom: (N, 2) the filter's points in ``odom`` [m].
        x, y, c, s: the base pose in ``odom``: position [m], cos and sin of its yaw.
        T_base_grasp, T_grasp_board: (4, 4) the grasp in ``base_link``, the board in the grasp.
        length_m, width_m: the board's length along the grasp's x and its width [m].
        mount_x_m, mount_y_m: the arm mount in ``base_link`` [m].
        arm_half_width_m: half the width of the arm's rectangle [m].
        human_offset_m: the partner stands this far beyond the board's far end [m].
        mask_radius_m: points closer to the partner than this are the partner's [m].
    """
    pts = np.empty_like(points_odom)  # (pts − p) @ [[c, −s], [s, c]], numpy's rounding
    points_in_frame(points_odom, x, y, c, -s, s, c, pts)
    bx, by, byaw = planar_pose_of_product(T_base_grasp, T_grasp_board)
    cb, sb = math.cos(byaw), math.sin(byaw)
    gx, gy = T_base_grasp[0, 3], T_base_grasp[1, 3]
    reach = hypot(gx - mount_x_m, gy - mount_y_m)
    shapes = np.empty((2, 5))
    shapes[0, 0] = 0.5 * length_m
    shapes[0, 1] = 0.5 * width_m
    shapes[0, 2] = bx + 0.5 * length_m * cb
    shapes[0, 3] = by + 0.5 * length_m * sb
    shapes[0, 4] = byaw
    shapes[1, 0] = 0.5 * reach
    shapes[1, 1] = arm_half_width_m
    shapes[1, 2] = 0.5 * (gx + mount_x_m)
    shapes[1, 3] = 0.5 * (gy + mount_y_m)
    shapes[1, 4] = math.atan2(gy - mount_y_m, gx - mount_x_m)
    end_x = bx + (length_m + human_offset_m) * cb
    end_y = by + (length_m + human_offset_m) * sb
    if not (math.isfinite(end_x) and math.isfinite(end_y)):
        return pts, shapes
    keep = farther_than(pts, end_x, end_y, mask_radius_m)
    n_keep = 0
    for i in range(keep.shape[0]):
        n_keep += 1 if keep[i] else 0
    if n_keep == keep.shape[0]:
        return pts, shapes
    out = np.empty((n_keep, 2))
    j = 0
    for i in range(keep.shape[0]):
        if keep[i]:
            out[j, 0] = pts[i, 0]
            out[j, 1] = pts[i, 1]
            j += 1
    return out, shapes
