"""Compiled (numba) loops of :mod:`loadshare.controller`: the same arithmetic as the Python they
replaced, in the same order (kept in ``tests/reference/controller_cover.py``; the desired pose's
Python is ``Controller._desired_pose_error_in_python``), to the bit."""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._blas_kernels import planar_pose_of_product, points_in_frame, product3
from loadshare._exact_math_kernels import hypot
from loadshare._rotation_kernels import (
    matrix_of_unit_quat,
    quat_of_matrix,
    quat_of_rotvec,
    rotvec_of_unit_quat,
    unit_quat,
)
from loadshare.io_types import FloatArray
from loadshare.obstacles._human_mask_kernels import farther_than
from loadshare.safety._limits_kernels import bounded_ee_offset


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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def desired_pose_error(x_error: FloatArray, twist_ee_rel_des: FloatArray, max_offset_m: float,
                       max_angle_rad: float, p_eq_base: FloatArray, R_eq_base: FloatArray,
                       T_base_grasp: FloatArray
                       ) -> tuple[bool, FloatArray, FloatArray, FloatArray]:  # pragma: no cover
    """The cycle's desired grasp pose and its error, from the admittance's virtual state.

    The EE offset bounded to the arm's workspace (``bound_ee_offset``), ``X_des = X_eq ⊕ X_error``
    (``p_des = p_eq + x[:3]``, ``R_des = R(x[3:]) R_eq``), and the error of the measured grasp to
    it: ``(p_des − p_grasp, log(R_des R_graspᵀ))``; ``Controller._desired_pose_error_in_python``
    with the same floats.

    Returns:
        (done: False when an input or an intermediate is not finite (then the Python steps run and
        raise, naming it; nothing else is meaningful), the bounded X_error (6,), the bounded
        relative EE twist (6,), the pose error (6,) [m, rad]).
    """
    for j in range(6):
        if not (math.isfinite(x_error[j]) and math.isfinite(twist_ee_rel_des[j])):
            return False, x_error, twist_ee_rel_des, x_error
    x_b, v_b, _ = bounded_ee_offset(x_error, twist_ee_rel_des, max_offset_m, max_angle_rad)
    # R(x[3:]): rotations.matrix_from_rotvec
    qx, qy, qz, qw = quat_of_rotvec(x_b[3], x_b[4], x_b[5])
    n, (ux, uy, uz, uw) = unit_quat(qx, qy, qz, qw)
    if not n >= 1e-12:
        return False, x_b, v_b, x_b
    R_des = product3(matrix_of_unit_quat(ux, uy, uz, uw), R_eq_base, False)
    R_err = product3(R_des, T_base_grasp, True)  # R_des @ T_base_grasp[:3, :3].T
    for i in range(3):
        for j in range(3):
            if not math.isfinite(R_err[i, j]):
                return False, x_b, v_b, x_b
    # log(R_err): rotations.rotvec_from_matrix
    q = quat_of_matrix(R_err[0, 0], R_err[0, 1], R_err[0, 2], R_err[1, 0], R_err[1, 1],
                       R_err[1, 2], R_err[2, 0], R_err[2, 1], R_err[2, 2])
    if not (math.isfinite(q[0]) and math.isfinite(q[1]) and math.isfinite(q[2])
            and math.isfinite(q[3])):
        return False, x_b, v_b, x_b
    n, (ux, uy, uz, uw) = unit_quat(q[0], q[1], q[2], q[3])
    if not n >= 1e-12:
        return False, x_b, v_b, x_b
    rotvec = rotvec_of_unit_quat(ux, uy, uz, uw)
    pose_error = np.empty(6)
    for i in range(3):
        pose_error[i] = (p_eq_base[i] + x_b[i]) - T_base_grasp[i, 3]
        pose_error[3 + i] = rotvec[i]
    return True, x_b, v_b, pose_error
