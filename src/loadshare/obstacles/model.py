"""The interface every obstacle model offers the controller (:class:`ObstacleModel`).

Per control cycle :class:`loadshare.controller.Controller` calls, in this order:

1. :meth:`ObstacleModel.start_cycle` (every cycle, faults or not);
2. :meth:`ObstacleModel.ingest_scans` with the cycle's valid new scans (when there are any and the
   odometry is valid);
3. :meth:`ObstacleModel.step`: F_obs on the base, whether the pull is blocked, the clearance
   (when ``obstacle.enabled`` and no input faulted);
4. :meth:`ObstacleModel.speed_cap_mps` and :meth:`ObstacleModel.yaw_rate_cap_radps` on the virtual
   base twist (cycles without faults);

and reads :attr:`ObstacleModel.points_odom` (the safety filter's remembered obstacles) after an
ingest and :attr:`ObstacleModel.costmap` (the map a ROS node publishes) whenever it likes.
:meth:`ObstacleModel.reset` forgets everything; :meth:`ObstacleModel.close` frees what the model
holds (a thread). The models are built by name (:mod:`loadshare.obstacles.registry`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from loadshare.io_types import FloatArray, ScanInput

if TYPE_CHECKING:
    from loadshare.costmap import Costmap
    from loadshare.params import ControllerParams


@dataclass(frozen=True)
class ModelContext:
    """What a controller tells an obstacle model when it builds one.

    Attributes:
        params: every controller parameter.
        half_extents_m: (hx, hy) base footprint half sides [m].
        T_grasp_board: (4, 4) the board frame in the grasp frame (fixed).
        T_grasp_board_end: (4, 4) the board's far end (where the partner holds) in the grasp frame.
        keep_points: the safety filter reads :attr:`ObstacleModel.points_odom` (a model that
            needs no remembered points of its own may keep none when false).
        display_costmap: someone may read :attr:`ObstacleModel.costmap` (a ROS node publishes
            it). A model that does not read its costmap itself (``field``) then keeps one
            updated from the raw scans; when false (the simulator, which publishes nothing) it
            need not, and its costmap stays empty.
    """

    params: ControllerParams
    half_extents_m: tuple[float, float]
    T_grasp_board: FloatArray
    T_grasp_board_end: FloatArray
    keep_points: bool
    display_costmap: bool = True


class ScanObservation:
    """One valid new scan of one LIDAR, as the controller hands it to the model.

    Attributes:
        name: which input (``scan`` or ``rear_scan``).
        scan: the LaserScan as received.
        laser_pose_base: (3,) that LIDAR's (x, y, yaw) in ``base_link``.
        laser_pose_odom: (3,) its (x, y, yaw) in ``odom`` when the scan was taken.
    """

    def __init__(
        self,
        name: str,
        scan: ScanInput,
        laser_pose_base: FloatArray,
        laser_pose_odom: FloatArray,
        fuse: Callable[[], ScanInput],
    ) -> None:
        self.name = name
        self.scan = scan
        self.laser_pose_base = laser_pose_base
        self.laser_pose_odom = laser_pose_odom
        self._fuse = fuse
        self._fused: ScanInput | None = None

    @property
    def fused(self) -> ScanInput:
        """The scan fused with the LIDAR's previous ones (:class:`~loadshare.safety.scan_points.ScanFusion`;
        the scan itself with ``field_model.fusion_gate_m = 0``). Fused on first access: the fusion
        of a LIDAR advances only in runs where some reader (a model, the safety filter) uses it."""
        if self._fused is None:
            self._fused = self._fuse()
        return self._fused


@dataclass(frozen=True)
class ObstacleStep:
    """An obstacle model's output of one control step.

    Attributes:
        wrench_obs: (3,) [N, N, N·m] F_obs (fx, fy, tau_z) on the base, ``base_link`` axes.
        blocked: the pull runs into a dead end (the status says so).
        clearance_m: the model's smallest clearance of base (and board) to obstacles [m], or
            None when the model does not measure one (the variable admittance then keeps its
            passage gains off).
    """

    wrench_obs: FloatArray
    blocked: bool = False
    clearance_m: float | None = None


class ObstacleModel(Protocol):
    """An obstacle model: scans in, a wrench on the base, a speed cap and points out."""

    @property
    def costmap(self) -> Costmap:
        """The local costmap to publish (a model that reads none still keeps one to show)."""
        ...

    @property
    def points_odom(self) -> FloatArray:
        """(N, 2) [m] remembered obstacle points in ``odom`` for the safety filter, as of the
        last :meth:`ingest_scans` (with the partner masked where the model masks them)."""
        ...

    def start_cycle(self) -> None:
        """The start of a control cycle (the thesis costmap publishes the last cycle's update)."""
        ...

    def ingest_scans(
        self,
        scans: Sequence[ScanObservation],
        pose_odom: FloatArray,
        T_base_grasp: FloatArray | None,
    ) -> None:
        """Take this cycle's valid new scans.

        Args:
            scans: one or two observations (front LIDAR first).
            pose_odom: (3,) base pose (x, y, yaw) in ``odom`` [m, m, rad].
            T_base_grasp: (4, 4) the grasp in ``base_link`` at the measured arm, or None when the
                joint measurement is invalid (then nothing may depend on where the partner is).
        """
        ...

    def step(
        self, pose_odom: FloatArray, wrench_ext: FloatArray, dt_s: float, T_base_grasp: FloatArray
    ) -> ObstacleStep:
        """F_obs of one control step.

        Args:
            pose_odom: (3,) base pose in ``odom``.
            wrench_ext: (6,) [N, N·m] the partner's filtered wrench at the grasp.
            dt_s: the cycle's (clamped) period [s].
            T_base_grasp: (4, 4) the grasp in ``base_link``.
        """
        ...

    def speed_cap_mps(
        self, pose_odom: FloatArray, twist_base: FloatArray, t_s: float, max_speed_mps: float
    ) -> float:
        """Planar speed [m/s] the base may move at with ``twist_base`` (``inf``: no cap)."""
        ...

    def yaw_rate_cap_radps(
        self, pose_odom: FloatArray, yaw_rate_radps: float, t_s: float, max_yaw_rate_radps: float
    ) -> float:
        """Yaw rate [rad/s] the base may turn at with ``yaw_rate_radps`` (``inf``: no cap)."""
        ...

    def reset(self) -> None:
        """Forget every obstacle (and the costmap)."""
        ...

    def close(self) -> None:
        """Free what the model holds (the costmap's update thread)."""
        ...


def no_points() -> FloatArray:
    """(0, 2): no remembered points."""
    return np.zeros((0, 2))
