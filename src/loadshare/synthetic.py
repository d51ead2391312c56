"""A physics-free test bench for the controller: kinematic plant, analytic 2D LIDAR, ideal F/T sensor.

It needs neither MuJoCo nor ROS, so it serves the no-simulator example, the benchmarks and
integration tests of :class:`loadshare.controller.Controller`. The base and the arm follow their
commands exactly (the base within nothing but what the controller commands), the LIDAR is exact ray
casting against axis-aligned boxes in the plane, and the F/T sensor reads the human's wrench at the
grasp transformed to the sensor frame plus the payload's weight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from loadshare.footprint import rectangle_distance_local
from loadshare.io_types import (
    ControllerInputs,
    FloatArray,
    JointStateInput,
    OdometryInput,
    ScanInput,
    WrenchInput,
)
from loadshare.kinematics import RobotModel
from loadshare.params import WrenchParams


@dataclass(frozen=True)
class Box2D:
    """An axis-aligned box obstacle in odom: centre (x, y) and size (sx, sy) [m]."""

    center_xy_m: tuple[float, float]
    size_xy_m: tuple[float, float]

    @property
    def lo(self) -> FloatArray:
        """Lower corner [m]."""
        return np.asarray(self.center_xy_m) - 0.5 * np.asarray(self.size_xy_m)

    @property
    def hi(self) -> FloatArray:
        """Upper corner [m]."""
        return np.asarray(self.center_xy_m) + 0.5 * np.asarray(self.size_xy_m)


def cast_rays_2d(
    origin_xy: FloatArray, angles_world: FloatArray, boxes: Sequence[Box2D], range_max_m: float
) -> FloatArray:
    """Exact ranges from ``origin_xy`` along ``angles_world`` to the nearest box (slab method).

    Returns:
        (N,) ranges [m]; +Inf where a ray meets nothing within ``range_max_m`` (REP 117 no return).
    """
    d = np.stack([np.cos(angles_world), np.sin(angles_world)], axis=1)  # (N, 2)
    best = np.full(angles_world.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        for box in boxes:
            t1 = (box.lo - origin_xy) * inv
            t2 = (box.hi - origin_xy) * inv
            t_near = np.nanmax(np.minimum(t1, t2), axis=1)
            t_far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (t_far >= t_near) & (t_far > 0.0)
            t_hit = np.where(t_near > 0.0, t_near, 0.0)
            best = np.where(hit & (t_hit < best), t_hit, best)
    return np.where(best < range_max_m, best, np.inf)


@dataclass
class SyntheticBench:
    """Kinematic robot + human pull + 2D boxes; produces :class:`ControllerInputs` each cycle.

    Attributes:
        model: kinematics of the robot (frames of the LIDAR, sensor and grasp).
        boxes: obstacles.
        wrench_human_grasp: (6,) [N, N·m] the human's wrench at the grasp, base_link axes.
        pose_odom: (3,) base pose; q_arm: (6,) arm joints.
    """

    model: RobotModel
    boxes: list[Box2D] = field(default_factory=list)
    wrench_human_grasp: FloatArray = field(default_factory=lambda: np.zeros(6))
    pose_odom: FloatArray = field(default_factory=lambda: np.zeros(3))
    q_arm: FloatArray = field(default_factory=lambda: np.zeros(6))
    twist_base: FloatArray = field(default_factory=lambda: np.zeros(3))
    qdot_arm: FloatArray = field(default_factory=lambda: np.zeros(6))
    payload: WrenchParams = field(default_factory=WrenchParams)
    t_s: float = 0.0
    scan_beams: int = 1081
    scan_fov_rad: float = np.deg2rad(270.0)
    scan_range_min_m: float = 0.06
    scan_range_max_m: float = 10.0

    def __post_init__(self) -> None:
        T = self.model.frame_pose_base(np.zeros(6), "laser")
        self._laser_xy_base = T[:2, 3].copy()
        self._laser_yaw_base = float(np.arctan2(T[1, 0], T[0, 0]))
        self._beam_angles = -0.5 * self.scan_fov_rad + np.arange(
            self.scan_beams
        ) * self.scan_fov_rad / (self.scan_beams - 1)

    def scan(self) -> ScanInput:
        """The LIDAR scan at the current pose."""
        c, s = np.cos(self.pose_odom[2]), np.sin(self.pose_odom[2])
        origin = self.pose_odom[:2] + np.array([[c, -s], [s, c]]) @ self._laser_xy_base
        yaw = self.pose_odom[2] + self._laser_yaw_base
        ranges = cast_rays_2d(origin, yaw + self._beam_angles, self.boxes, self.scan_range_max_m)
        return ScanInput(
            ranges_m=ranges,
            angle_min_rad=float(self._beam_angles[0]),
            angle_increment_rad=float(self._beam_angles[1] - self._beam_angles[0]),
            range_min_m=self.scan_range_min_m,
            range_max_m=self.scan_range_max_m,
            stamp_s=self.t_s,
        )

    def wrench_reading(self) -> FloatArray:
        """What the F/T sensor reads: the human wrench at the grasp plus the payload weight, ft axes."""
        T_bg = self.model.frame_pose_base(self.q_arm, "grasp")
        T_bs = self.model.frame_pose_base(self.q_arm, "ft_sensor")
        R = T_bs[:3, :3]
        f_g, m_g = self.wrench_human_grasp[:3], self.wrench_human_grasp[3:]
        m_ft = m_g + np.cross(T_bg[:3, 3] - T_bs[:3, 3], f_g)
        f_s, m_s = R.T @ f_g, R.T @ m_ft
        f_w = R.T @ np.array([0.0, 0.0, -self.payload.payload_mass_kg * self.payload.gravity_mps2])
        return np.concatenate(
            [f_s + f_w, m_s + np.cross(np.asarray(self.payload.payload_com_m), f_w)]
        )

    def inputs(self, with_scan: bool = True) -> ControllerInputs:
        """The controller inputs of this instant."""
        return ControllerInputs(
            t_s=self.t_s,
            wrench=WrenchInput(self.wrench_reading(), self.t_s),
            odometry=OdometryInput(self.pose_odom.copy(), self.twist_base.copy(), self.t_s),
            joints=JointStateInput(self.q_arm.copy(), self.qdot_arm.copy(), self.t_s),
            scan=self.scan() if with_scan else None,
        )

    def apply(self, twist_base: FloatArray, joint_velocities: FloatArray, dt_s: float) -> None:
        """Move the kinematic plant for ``dt_s`` with the commanded twist (base_link) and joint rates."""
        yaw = self.pose_odom[2]
        c, s = np.cos(yaw), np.sin(yaw)
        self.pose_odom = self.pose_odom + dt_s * np.array(
            [
                c * twist_base[0] - s * twist_base[1],
                s * twist_base[0] + c * twist_base[1],
                twist_base[2],
            ]
        )
        self.q_arm = self.q_arm + dt_s * np.asarray(joint_velocities)
        self.twist_base = np.asarray(twist_base, dtype=np.float64).copy()
        self.qdot_arm = np.asarray(joint_velocities, dtype=np.float64).copy()
        self.t_s += dt_s

    def footprint_clearance_m(self, half_extents_m: tuple[float, float] = (0.48, 0.40)) -> float:
        """Exact distance between the rotated base rectangle and the nearest box [m] (0 if they overlap).

        Two disjoint convex polygons are nearest at a vertex of one of them, so the distance is the
        smallest vertex-to-polygon distance both ways.
        """
        best = np.inf
        c, s = np.cos(self.pose_odom[2]), np.sin(self.pose_odom[2])
        R = np.array([[c, -s], [s, c]])
        hx, hy = half_extents_m
        corners_b = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        corners_w = self.pose_odom[:2] + corners_b @ R.T
        for box in self.boxes:
            lo, hi = box.lo, box.hi
            # the footprint's corners against the (axis-aligned) box, the box's against the
            # footprint, each with the one rectangle distance (footprint.py); 0 where they overlap
            centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            d_rect_to_box, _ = rectangle_distance_local(corners_w - centre, (half[0], half[1]))
            box_corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
            local = (box_corners - self.pose_odom[:2]) @ R
            d_box_to_rect, _ = rectangle_distance_local(local, (hx, hy))
            best = min(best, float(d_rect_to_box.min()), float(d_box_to_rect.min()))
        return max(float(best), 0.0)
