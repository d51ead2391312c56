"""Message conversions: exact round trips through serialised ROS messages, and structural faults."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

pytest.importorskip("rospy")

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import JointState, LaserScan

from loadshare.errors import InputError
from loadshare.io_types import JointStateInput, OdometryInput, ScanInput, WrenchInput
from loadshare.ros.config import DEFAULT_JOINT_NAMES
from loadshare.ros.convert import converter as convert


def _wire(msg, cls):  # type: ignore[no-untyped-def]
    """Serialise and parse back, as a subscriber receives it."""
    buf = io.BytesIO()
    msg.serialize(buf)
    out = cls()
    out.deserialize(buf.getvalue())
    return out


def test_odometry_yaw_survives_the_quaternion_round_trip_for_any_angle() -> None:
    rng = np.random.default_rng(4)
    for yaw in rng.uniform(-math.pi, math.pi, 50):
        odom = OdometryInput(np.array([1.5, -2.0, yaw]), np.array([0.3, -0.1, 0.2]), 12.34)
        back = convert.odometry_from_msg(
            _wire(convert.odometry_input_to_msg(odom, "odom", "base_link"), Odometry)
        )
        assert back.pose_odom[2] == pytest.approx(yaw, abs=1e-12)
        np.testing.assert_allclose(back.pose_odom[:2], odom.pose_odom[:2])
        np.testing.assert_allclose(back.twist_base, odom.twist_base)
        assert back.stamp_s == pytest.approx(12.34, abs=1e-9)


def test_yaw_of_a_general_quaternion_is_the_heading_of_its_rotated_x_axis() -> None:
    rng = np.random.default_rng(5)
    for q in rng.normal(size=(50, 4)):
        x, y, z, w = q / np.linalg.norm(q)
        # First column of the rotation matrix, projected on the floor.
        r00 = 1 - 2 * (y * y + z * z)
        r10 = 2 * (x * y + w * z)
        assert convert.yaw_from_quat(x, y, z, w) == pytest.approx(math.atan2(r10, r00), abs=1e-12)


def test_wrench_and_scan_round_trip_keep_rep117_values() -> None:
    w = WrenchInput(np.array([1.0, -2.0, 3.5, 0.1, -0.2, 0.3]), 3.25)
    back = convert.wrench_from_msg(
        _wire(convert.wrench_input_to_msg(w, "ft_sensor"), WrenchStamped)
    )
    np.testing.assert_array_equal(back.wrench_ft, w.wrench_ft)
    ranges = np.array([0.5, np.inf, -np.inf, np.nan, 9.99] * 216 + [1.0])  # 1081 beams
    scan = ScanInput(ranges, -0.75 * math.pi, 1.5 * math.pi / 1080, 0.06, 10.0, 7.0)
    back_scan = convert.scan_from_msg(_wire(convert.scan_input_to_msg(scan, "laser"), LaserScan))
    assert back_scan.ranges_m.size == 1081
    assert np.array_equal(np.isnan(back_scan.ranges_m), np.isnan(ranges))
    finite = np.isfinite(ranges)
    np.testing.assert_allclose(
        back_scan.ranges_m[finite], ranges[finite], rtol=1e-7
    )  # float32 on the wire
    assert np.array_equal(
        back_scan.ranges_m[~finite & ~np.isnan(ranges)], ranges[~finite & ~np.isnan(ranges)]
    )


def test_a_scan_whose_ranges_disagree_with_its_angles_is_refused() -> None:
    scan = ScanInput(np.ones(1081), -0.75 * math.pi, 1.5 * math.pi / 1080, 0.06, 10.0, 1.0)
    msg = convert.scan_input_to_msg(scan, "laser")
    msg.ranges = msg.ranges[:1000]
    with pytest.raises(InputError, match="1000 values"):
        convert.scan_from_msg(msg)


def test_joint_states_are_picked_by_name_in_controller_order() -> None:
    rng = np.random.default_rng(6)
    q, qd = rng.normal(size=6), rng.normal(size=6)
    order = rng.permutation(6)
    msg = JointState(
        name=["gripper_finger"] + [DEFAULT_JOINT_NAMES[i] for i in order],
        position=[0.3] + [q[i] for i in order],
        velocity=[0.0] + [qd[i] for i in order],
    )
    back = convert.joints_from_msg(_wire(msg, JointState), DEFAULT_JOINT_NAMES)
    assert back is not None
    np.testing.assert_array_equal(back.positions_rad, q)
    np.testing.assert_array_equal(back.velocities_radps, qd)


def test_joint_states_lacking_arm_joints_are_refused_naming_them() -> None:
    msg = convert.joints_input_to_msg(
        JointStateInput(np.zeros(6), np.zeros(6), 1.0), DEFAULT_JOINT_NAMES
    )
    msg.name, msg.position, msg.velocity = msg.name[:5], msg.position[:5], msg.velocity[:5]
    with pytest.raises(InputError, match="wrist_3_joint"):
        convert.joints_from_msg(msg, DEFAULT_JOINT_NAMES)
    other = JointState(name=["finger_1"], position=[0.1], velocity=[0.0])
    assert convert.joints_from_msg(other, DEFAULT_JOINT_NAMES) is None  # another device: not ours


def test_costmap_cells_land_at_row_major_indices_with_the_origin_at_the_corner() -> None:
    grid = np.zeros((100, 100), dtype=np.int8)
    grid[10, 70] = 100  # row = y index, column = x index
    grid[99, 0] = 42
    msg = _wire(
        convert.costmap_to_msg(grid, np.array([-1.47, -1.50]), 0.03, "odom", 1.0), OccupancyGrid
    )
    assert (msg.info.width, msg.info.height) == (100, 100)
    assert msg.data[10 * 100 + 70] == 100 and msg.data[99 * 100] == 42
    assert sum(1 for v in msg.data if v) == 2
    assert msg.info.origin.position.x == pytest.approx(-1.47)
    assert msg.info.resolution == pytest.approx(0.03)


def test_commands_round_trip_in_joint_name_order() -> None:
    qd = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    np.testing.assert_array_equal(
        convert.joint_velocities_from_msg(convert.joint_velocities_to_msg(qd)), qd
    )
    traj = convert.joint_trajectory_to_msg(DEFAULT_JOINT_NAMES, qd[::-1], qd, 0.01)
    traj.joint_names = traj.joint_names[::-1]  # a driver may list them in any order
    traj.points[0].positions = traj.points[0].positions[::-1]
    np.testing.assert_array_equal(
        convert.joint_positions_from_trajectory(traj, DEFAULT_JOINT_NAMES), qd[::-1]
    )
    np.testing.assert_array_equal(
        convert.twist_from_msg(convert.twist_to_msg(np.array([0.2, -0.1, 0.3]))), [0.2, -0.1, 0.3]
    )
