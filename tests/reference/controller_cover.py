"""Reference: the controller's board-and-arm cover as it was before its compiled call (issue 16,
session 13), numpy and plain floats: the points in ``base_link``, the two rectangles, the safety
filter's body table built in Python (``SafetyFilter.set_extra_bodies`` of session 12) and the
partner's mask. Kept to check ``_controller_kernels.cover_board_and_arm`` and
``_filter_kernels.bodies_table`` against, on seeded random inputs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from loadshare.io_types import FloatArray


@dataclass(frozen=True)
class Body:
    """A rectangle in ``base_link`` (as ``loadshare.safety.filter.BodyRectangle``)."""

    half_extents_m: tuple[float, float]
    center_xy_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    above_what_is_inside: bool = False


def cover_board_and_arm(points_odom: FloatArray, pose_odom: FloatArray, T_base_grasp: FloatArray,
                        T_grasp_board: FloatArray, length: float, width: float,
                        mount: tuple[float, float], arm_half_width: float, human_offset: float,
                        mask_radius: float) -> tuple[FloatArray, tuple[Body, Body]]:
    """The points in ``base_link`` without the partner's, and the board's and the arm's bodies."""
    c0, s0 = math.cos(pose_odom[2]), math.sin(pose_odom[2])
    points_base = (points_odom - pose_odom[:2]) @ np.array([[c0, -s0], [s0, c0]])
    T = T_base_grasp @ T_grasp_board
    board = (T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0]))
    c, s = math.cos(board[2]), math.sin(board[2])
    gx, gy = float(T_base_grasp[0, 3]), float(T_base_grasp[1, 3])
    reach = math.hypot(gx - mount[0], gy - mount[1])
    bodies = (
        Body((0.5 * length, 0.5 * width),
             (board[0] + 0.5 * length * c, board[1] + 0.5 * length * s), board[2],
             above_what_is_inside=True),
        Body((0.5 * reach, arm_half_width), (0.5 * (gx + mount[0]), 0.5 * (gy + mount[1])),
             math.atan2(gy - mount[1], gx - mount[0])),
    )
    end_x = board[0] + (length + human_offset) * c
    end_y = board[1] + (length + human_offset) * s
    if not (math.isfinite(end_x) and math.isfinite(end_y)):
        return points_base, bodies
    d = points_base - np.array([end_x, end_y])
    keep = np.einsum("ij,ij->i", d, d) > mask_radius * mask_radius
    return (points_base if keep.all() else points_base[keep]), bodies


def bodies_table(footprint: tuple[float, float], extra: tuple[Body, ...], d_stop_m: float,
                 max_penetration_m: float) -> tuple[FloatArray, FloatArray, float]:
    """The filter's body table, the moved bodies' frames and the largest radius, in Python."""
    bodies = (Body(footprint), *extra)
    above, penetration = 0.5 * d_stop_m, -max_penetration_m
    table = np.empty((len(bodies), 8))
    radii = []
    frames: list[tuple[int, float, float, float, float, float, float]] = []
    for i, body in enumerate(bodies):
        hx, hy = body.half_extents_m
        cx, cy = body.center_xy_m
        yaw = body.yaw_rad
        radius = math.hypot(cx, cy) + math.hypot(hx, hy)
        radii.append(radius)
        moved = cx != 0.0 or cy != 0.0 or yaw != 0.0
        table[i] = (hx, hy, cx, cy, yaw, radius,
                    above if body.above_what_is_inside else penetration, 1.0 if moved else 0.0)
        if moved:
            c, s = math.cos(yaw), math.sin(yaw)
            frames.append((i, cx, cy, c, -s, s, c))
    return table, np.array(frames, dtype=np.float64).reshape(-1, 7), max(radii)
