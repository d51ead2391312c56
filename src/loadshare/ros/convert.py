"""Conversions between ROS 1 messages and the controller's plain data (:mod:`loadshare.io_types`).

Inputs (sensor messages → io_types) raise :class:`~loadshare.errors.InputError` for messages that
are structurally unusable (a JointState lacking some of the arm joints, a LaserScan whose number of
ranges disagrees with its own angles); numeric trouble inside a well-formed message (NaN in a
wrench) passes through, because the controller's input checks fault on it. Outputs build plain
messages (``rospy.numpy_msg`` is broken with numpy ≥ 2.3). Vectors are (linear xyz, angular
xyz), REP 103.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rospy
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from loadshare.errors import InputError
from loadshare.io_types import FloatArray, JointStateInput, OdometryInput, ScanInput, WrenchInput


# ------------------------------------------------------------------------------------------ time
def stamp_to_s(stamp: rospy.Time) -> float:
    """A ROS time as float seconds."""
    return float(stamp.secs) + 1e-9 * float(stamp.nsecs)


def time_from_s(t_s: float) -> rospy.Time:
    """Float seconds (≥ 0) as a ROS time, rounded to the nanosecond (genpy's from_sec truncates)."""
    ns = round(max(float(t_s), 0.0) * 1e9)
    return rospy.Time(ns // 1_000_000_000, ns % 1_000_000_000)


def clock_msg(t_s: float) -> Clock:
    """The /clock message of simulated time ``t_s``."""
    return Clock(clock=time_from_s(t_s))


def yaw_from_quat(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a quaternion (x, y, z, w): the rotation about z of its z-y-x Euler angles."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# ------------------------------------------------------------------------------------------ inputs
def wrench_from_msg(msg: WrenchStamped) -> WrenchInput:
    """FT sensor reading in the sensor's own frame (what rq_sensor publishes)."""
    f, m = msg.wrench.force, msg.wrench.torque
    return WrenchInput(
        np.array([f.x, f.y, f.z, m.x, m.y, m.z], dtype=np.float64), stamp_to_s(msg.header.stamp)
    )


def scan_from_msg(msg: LaserScan, frame: str = "laser") -> ScanInput:
    """A LaserScan as :class:`ScanInput` (REP 117 values kept).

    Raises:
        InputError: the number of ranges disagrees with ``angle_min``, ``angle_max`` and
            ``angle_increment`` (a truncated or corrupted scan).
    """
    n = len(msg.ranges)
    span, inc = msg.angle_max - msg.angle_min, msg.angle_increment
    if not (math.isfinite(span) and math.isfinite(inc) and inc != 0.0):
        raise InputError(f"scan.angle_increment = {inc!r}: must be finite and non-zero")
    expected = round(span / inc) + 1
    if n != expected:
        raise InputError(
            f"scan.ranges has {n} values: its angles [{msg.angle_min:.4f}, {msg.angle_max:.4f}] "
            f"rad at {inc:.6f} rad need {expected}"
        )
    return ScanInput(
        ranges_m=np.asarray(msg.ranges, dtype=np.float64),
        angle_min_rad=float(msg.angle_min),
        angle_increment_rad=float(inc),
        range_min_m=float(msg.range_min),
        range_max_m=float(msg.range_max),
        stamp_s=stamp_to_s(msg.header.stamp),
        frame=frame,
    )


def odometry_from_msg(msg: Odometry) -> OdometryInput:
    """Planar base state: pose (x, y, yaw) in the odometry frame, twist in child-frame axes."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return OdometryInput(
        pose_odom=np.array([p.x, p.y, yaw_from_quat(q.x, q.y, q.z, q.w)], dtype=np.float64),
        twist_base=np.array([v.x, v.y, w.z], dtype=np.float64),
        stamp_s=stamp_to_s(msg.header.stamp),
    )


def joints_from_msg(msg: JointState, joint_names: Sequence[str]) -> JointStateInput | None:
    """The arm joints of a JointState, in ``joint_names`` order.

    Returns:
        None when the message names none of the arm joints (another device's joint states on the
        same topic, e.g. the gripper's); otherwise the arm's positions and velocities.

    Raises:
        InputError: some arm joints are missing, or positions/velocities do not match the names.
    """
    index = {name: i for i, name in enumerate(msg.name)}
    present = [n for n in joint_names if n in index]
    if not present:
        return None
    missing = [n for n in joint_names if n not in index]
    if missing:
        raise InputError(
            f"joint_states lacks {', '.join(missing)}: must name all of {', '.join(joint_names)}"
        )
    if len(msg.position) != len(msg.name) or len(msg.velocity) != len(msg.name):
        raise InputError(
            f"joint_states has {len(msg.name)} names, {len(msg.position)} positions and "
            f"{len(msg.velocity)} velocities: must be equal"
        )
    idx = [index[n] for n in joint_names]
    return JointStateInput(
        positions_rad=np.array([msg.position[i] for i in idx], dtype=np.float64),
        velocities_radps=np.array([msg.velocity[i] for i in idx], dtype=np.float64),
        stamp_s=stamp_to_s(msg.header.stamp),
    )


# ------------------------------------------------------------------------------------------ outputs
def twist_to_msg(twist_base: FloatArray) -> Twist:
    """Planar base twist (vx, vy, wz) in base_link as cmd_vel."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = (float(v) for v in twist_base[:3])
    return msg


def joint_velocities_to_msg(joint_velocities_radps: FloatArray) -> Float64MultiArray:
    """Arm joint velocities for ros_control's ``joint_group_vel_controller``."""
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="joints", size=len(joint_velocities_radps), stride=1)
    ]
    msg.data = [float(v) for v in joint_velocities_radps]
    return msg


def joint_trajectory_to_msg(
    joint_names: Sequence[str],
    positions_rad: FloatArray,
    velocities_radps: FloatArray,
    time_from_start_s: float,
) -> JointTrajectory:
    """One streamed trajectory point (header stamp 0: the trajectory controller starts it now)."""
    point = JointTrajectoryPoint(
        positions=[float(v) for v in positions_rad],
        velocities=[float(v) for v in velocities_radps],
        time_from_start=rospy.Duration(0, round(time_from_start_s * 1e9)),
    )
    msg = JointTrajectory(joint_names=list(joint_names), points=[point])
    return msg


def wrench_to_msg(wrench: FloatArray, frame: str, stamp_s: float) -> WrenchStamped:
    """A 6-vector (fx, fy, fz, mx, my, mz) as WrenchStamped."""
    msg = WrenchStamped()
    msg.header.stamp = time_from_s(stamp_s)
    msg.header.frame_id = frame
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in wrench[:6])
    return msg


def planar_wrench_to_msg(wrench_xy_tau: FloatArray, frame: str, stamp_s: float) -> WrenchStamped:
    """The planar obstacle force (fx, fy, tau_z) as WrenchStamped."""
    w = np.zeros(6)
    w[[0, 1, 5]] = np.asarray(wrench_xy_tau, dtype=np.float64)[:3]
    return wrench_to_msg(w, frame, stamp_s)


def costmap_to_msg(
    grid: np.ndarray, origin_m: FloatArray, resolution_m: float, frame: str, stamp_s: float
) -> OccupancyGrid:
    """A (size_y, size_x) grid of 0–100 costs as OccupancyGrid (row-major, x fastest).

    ``origin_m`` is the odom position of the corner of cell (0, 0).
    """
    grid = np.asarray(grid)
    msg = OccupancyGrid()
    msg.header.stamp = time_from_s(stamp_s)
    msg.header.frame_id = frame
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = float(resolution_m)
    msg.info.height, msg.info.width = (int(v) for v in grid.shape)
    msg.info.origin.position.x, msg.info.origin.position.y = (float(v) for v in origin_m[:2])
    msg.info.origin.orientation.w = 1.0
    msg.data = np.clip(grid, -1, 100).astype(np.int8).ravel().tolist()
    return msg


# ------------------------------------------------------------------------------ simulator side
def wrench_input_to_msg(wrench: WrenchInput, frame: str) -> WrenchStamped:
    """What an FT driver publishes for one reading."""
    return wrench_to_msg(wrench.wrench_ft, frame, wrench.stamp_s)


def scan_input_to_msg(scan: ScanInput, frame: str) -> LaserScan:
    """What a LIDAR driver publishes for one scan."""
    msg = LaserScan()
    msg.header.stamp = time_from_s(scan.stamp_s)
    msg.header.frame_id = frame
    n = int(np.asarray(scan.ranges_m).size)
    msg.angle_min = float(scan.angle_min_rad)
    msg.angle_increment = float(scan.angle_increment_rad)
    msg.angle_max = float(scan.angle_min_rad + (n - 1) * scan.angle_increment_rad)
    msg.range_min, msg.range_max = float(scan.range_min_m), float(scan.range_max_m)
    msg.ranges = np.asarray(scan.ranges_m, dtype=np.float64).tolist()
    return msg


def odometry_input_to_msg(odom: OdometryInput, frame: str, child_frame: str) -> Odometry:
    """What the base driver publishes: pose in ``frame``, twist in ``child_frame`` axes."""
    msg = Odometry()
    msg.header.stamp = time_from_s(odom.stamp_s)
    msg.header.frame_id, msg.child_frame_id = frame, child_frame
    x, y, yaw = (float(v) for v in odom.pose_odom[:3])
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = (
        math.sin(0.5 * yaw),
        math.cos(0.5 * yaw),
    )
    vx, vy, wz = (float(v) for v in odom.twist_base[:3])
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = vx, vy, wz
    return msg


def joints_input_to_msg(joints: JointStateInput, joint_names: Sequence[str]) -> JointState:
    """What the arm driver publishes (positions and velocities of the named joints; no efforts)."""
    msg = JointState()
    msg.header.stamp = time_from_s(joints.stamp_s)
    msg.name = list(joint_names)
    msg.position = [float(v) for v in joints.positions_rad]
    msg.velocity = [float(v) for v in joints.velocities_radps]
    return msg


def twist_from_msg(msg: Twist) -> FloatArray:
    """cmd_vel as (vx, vy, wz) in base_link; the non-planar components are ignored."""
    return np.array([msg.linear.x, msg.linear.y, msg.angular.z], dtype=np.float64)


def joint_velocities_from_msg(msg: Float64MultiArray, n_joints: int = 6) -> FloatArray:
    """A joint_group_vel_controller command.

    Raises:
        InputError: not exactly ``n_joints`` values.
    """
    if len(msg.data) != n_joints:
        raise InputError(f"arm velocity command has {len(msg.data)} values: must be {n_joints}")
    return np.asarray(msg.data, dtype=np.float64)


def joint_positions_from_trajectory(msg: JointTrajectory, joint_names: Sequence[str]) -> FloatArray:
    """The last point's positions of a streamed JointTrajectory, in ``joint_names`` order.

    Raises:
        InputError: no points, or a joint missing, or positions not matching the names.
    """
    index = {n: i for i, n in enumerate(msg.joint_names)}
    missing = [n for n in joint_names if n not in index]
    if missing or not msg.points or len(msg.points[-1].positions) != len(msg.joint_names):
        raise InputError(
            f"arm trajectory command with joints {list(msg.joint_names)} and {len(msg.points)} "
            f"points: must have a point with positions of {', '.join(joint_names)}"
        )
    pos = msg.points[-1].positions
    return np.array([pos[index[n]] for n in joint_names], dtype=np.float64)


def joint_velocities_from_trajectory(
    msg: JointTrajectory, joint_names: Sequence[str]
) -> FloatArray | None:
    """The last point's velocities in ``joint_names`` order (None when the point has none)."""
    index = {n: i for i, n in enumerate(msg.joint_names)}
    if not msg.points or len(msg.points[-1].velocities) != len(msg.joint_names):
        return None
    if any(n not in index for n in joint_names):
        return None
    vel = msg.points[-1].velocities
    return np.array([vel[index[n]] for n in joint_names], dtype=np.float64)
