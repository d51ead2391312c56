"""The ``field`` obstacle model as the controller uses it: memory, human mask, field, direction.

One object per controller. Per cycle :meth:`FieldObstacleModel.ingest_scans` fuses its scans (front
and rear LIDAR alike, in order) into the odom-frame memory with the human masked, and hands the
remembered points to the field once. Per control step :meth:`FieldObstacleModel.step` returns
F_obs (fx, fy, tau_z) including the direction proposal's tangential push, whether the pull is
blocked, and the speed cap toward never-seen space. See ``docs/field.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from loadshare.io_types import FloatArray, ScanInput
from loadshare.obstacles._field_model_kernels import model_step
from loadshare.obstacles.direction import DirectionProposal
from loadshare.obstacles.field import ObstacleField
from loadshare.obstacles.human_mask import human_keep_mask, human_position_odom
from loadshare.obstacles.memory import ObstacleMemory
from loadshare.params import FieldParams


@dataclass(frozen=True)
class FieldStep:
    """The field model's output of one control step.

    Attributes:
        wrench_obs: (3,) [N, N, N·m] F_obs on the base in ``base_link`` axes (field + proposal).
        blocked: the pull runs into a dead end (no free side).
        clearance_m: smallest clearance of base (and board) to the remembered points [m].
    """

    wrench_obs: FloatArray
    blocked: bool
    clearance_m: float


def planar_pose_of(T_base_frame: FloatArray) -> FloatArray:
    """(x, y, yaw) of a frame given as a 4×4 pose in ``base_link``."""
    return np.array([T_base_frame[0, 3], T_base_frame[1, 3], math.atan2(T_base_frame[1, 0], T_base_frame[0, 0])])


class FieldObstacleModel:
    """Memory + human mask + smooth footprint field + direction proposal.

    Args:
        params: the field group of the parameters.
        half_extents_m: base footprint half sides [m].
        board_length_m: carried board length [m].
    """

    def __init__(self, params: FieldParams, half_extents_m: tuple[float, float], board_length_m: float) -> None:
        self.params = params
        self.memory = ObstacleMemory(params, half_extents_m)
        self.field = ObstacleField(params, half_extents_m, board_length_m)
        self.direction = DirectionProposal(params, half_extents_m, board_length_m)
        self._points_odom: FloatArray = np.zeros((0, 2))

    @property
    def points_odom(self) -> FloatArray:
        """(N, 2) remembered obstacle points with the human masked [m] (for the safety filter)."""
        return self._points_odom

    def ingest_scan(
        self,
        scan: ScanInput,
        pose_odom: FloatArray,
        laser_pose_base: FloatArray,
        T_base_board_end: FloatArray | None,
        board_pose_base: FloatArray | None,
    ) -> None:
        """Fuse one scan into the memory and refresh the field's point set.

        Args:
            scan: the LaserScan.
            pose_odom: (3,) base pose when the scan was taken.
            laser_pose_base: (3,) that LIDAR's (x, y, yaw) in ``base_link``.
            T_base_board_end: (4, 4) ``board_end`` in ``base_link``, or None without valid arm
                kinematics: then nothing is masked (fail-safe).
            board_pose_base: (3,) board frame in ``base_link`` or None.
        """
        self.ingest_scans([(scan, laser_pose_base)], pose_odom, T_base_board_end, board_pose_base)

    def ingest_scans(
        self,
        scans: Sequence[tuple[ScanInput, FloatArray]],
        pose_odom: FloatArray,
        T_base_board_end: FloatArray | None,
        board_pose_base: FloatArray | None,
    ) -> None:
        """Fuse a cycle's scans, in order, into the memory; refresh the field's point set once.

        The same memory and point set as :meth:`ingest_scan` once per scan: the point set of a
        scan that is not the last is overwritten before anything reads it, so only the memory's
        forgetting at its stamp (:meth:`ObstacleMemory.forget`) is done for it (issue 16: the
        two-LIDAR update without the first scan's point set, field selection and human mask).

        Args:
            scans: (scan, that LIDAR's (x, y, yaw) in ``base_link``) pairs.
            pose_odom, T_base_board_end, board_pose_base: as in :meth:`ingest_scan`.
        """
        if not scans:
            return
        human = human_position_odom(pose_odom, T_base_board_end, self.params.human_offset_m)
        for k, (scan, laser_pose_base) in enumerate(scans):
            self.memory.insert_scan(scan, pose_odom, laser_pose_base, human)
            if k < len(scans) - 1:
                self.memory.forget(scan.stamp_s)
        pts, conf = self.memory.points(scans[-1][0].stamp_s)
        keep = human_keep_mask(pts, human, self.params.human_mask_radius_m)
        self._points_odom = pts[keep]
        self.field.update(self._points_odom, pose_odom, conf[keep], board_pose_base)

    def step(
        self, pose_odom: FloatArray, wrench_ext: FloatArray, dt_s: float, board_pose_base: FloatArray | None
    ) -> FieldStep:
        """F_obs of one control step (thesis (6.3) rows x, y, rz)."""
        pose_odom = np.asarray(pose_odom, dtype=np.float64)
        wrench_ext = np.asarray(wrench_ext, dtype=np.float64)
        if board_pose_base is not None:
            board_pose_base = np.asarray(board_pose_base, dtype=np.float64)
        field, direction = self.field, self.direction
        if (field.compiled_sums and pose_odom.shape == (3,) and wrench_ext.shape == (6,)
                and (board_pose_base is None or board_pose_base.shape == (3,))):
            x, y, yaw = pose_odom.tolist()
            check = x + y + yaw + float(wrench_ext.sum())
            bx = by = byaw = 0.0
            if board_pose_base is not None:
                bx, by, byaw = board_pose_base.tolist()
                check += bx + by + byaw
            if math.isfinite(check):
                # one compiled call: the floats of the two hot paths below, one after the other
                w, blocked, clearance = model_step(
                    field._base_pts, field._base_extra, field._board_pts, field._board_extra,
                    field._consts, field._filt, direction._state, direction._law,
                    direction._geometry, self._points_odom, direction._corners_base,
                    direction._board_local, x, y, yaw, board_pose_base is not None, bx, by, byaw,
                    float(wrench_ext[0]), float(wrench_ext[1]), float(dt_s))
                return FieldStep(wrench_obs=w, blocked=blocked, clearance_m=clearance)
        # the field's and the proposal's hot paths: the same floats as query() and update(),
        # without their diagnostics (a pose or wrench that is not finite still raises there)
        lst, clearance = self.field.query_checked(pose_odom, dt_s, board_pose_base)
        blocked = False
        if self.params.direction_enabled:
            fx, fy, blocked = self.direction.update_checked(
                pose_odom, wrench_ext, self._points_odom, dt_s, board_pose_base)
            lst = [lst[0] + fx, lst[1] + fy, lst[2] + 0.0]  # (numpy's sum of the two arrays)
        return FieldStep(wrench_obs=np.array(lst), blocked=blocked, clearance_m=float(clearance))

    def speed_cap_mps(self, pose_odom: FloatArray, twist_base: FloatArray, t_s: float, max_speed_mps: float) -> float:
        """Planar speed cap for moving toward never-seen space [m/s]."""
        return self.memory.speed_cap_mps(pose_odom, twist_base, t_s, max_speed_mps)

    def yaw_rate_cap_radps(self, pose_odom: FloatArray, yaw_rate_radps: float, t_s: float,
                           max_yaw_rate_radps: float) -> float:
        """Yaw-rate cap for turning the footprint's corners into never-seen space [rad/s]."""
        return self.memory.yaw_rate_cap_radps(pose_odom, yaw_rate_radps, t_s, max_yaw_rate_radps)

    def reset(self) -> None:
        """Forget the memory and the filters."""
        self.memory.reset()
        self.field.reset()
        self._points_odom = np.zeros((0, 2))
