"""What the controller node's subscribers do with a driver message, as plain functions.

Each function converts one message and offers it to its :class:`~loadshare.ros.input_slots.InputSlot`,
or offers the reason it is unusable (the slot then reports ``invalid_input`` naming the field). They
never raise on message content: wrong frames, a non-unit quaternion, a truncated scan, missing joints
are all refusals. The node's callbacks call them (and then acknowledge the message); the fuzz test
calls them directly with real messages, without a master.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState, LaserScan

from loadshare.errors import InputError
from loadshare.io_types import JointStateInput, OdometryInput, ScanInput, WrenchInput
from loadshare.ros.convert import converter as convert
from loadshare.ros.input_slots import InputSlot
from loadshare.ros.node_core import FT_FRAME, frame_error, odometry_frames_error
from loadshare.ros.tare import TareRequests

# The checks are the shared core's (the ROS 2 node applies the same ones through ControllerCore).
__all__ = ["FT_FRAME", "frame_error", "take_joints", "take_odometry", "take_scan", "take_wrench"]


def _stamp_s(msg: WrenchStamped | LaserScan | Odometry | JointState) -> float:
    try:
        return convert.stamp_to_s(msg.header.stamp)
    except (AttributeError, TypeError, ValueError, OverflowError):
        return math.nan  # the slot reports a non-finite stamp


def take_wrench(
    slot: InputSlot[WrenchInput], tare: TareRequests | None, msg: WrenchStamped
) -> None:
    """A WrenchStamped from the F/T driver (``ft_sensor`` frame)."""
    wrong = frame_error("wrench", msg.header.frame_id, FT_FRAME)
    if wrong is not None:
        slot.put_error(_stamp_s(msg), wrong)
        return
    wrench = convert.wrench_from_msg(msg)
    slot.put(wrench)
    if tare is not None:
        tare.record(wrench.stamp_s, wrench.wrench_ft)


def take_scan(slot: InputSlot[ScanInput], msg: LaserScan, frame: str) -> None:
    """A LaserScan of the LIDAR whose frame is ``frame``."""
    try:
        wrong = frame_error(slot.name, msg.header.frame_id, frame)
        if wrong is not None:
            raise InputError(wrong)
        slot.put(convert.scan_from_msg(msg, frame))
    except InputError as exc:
        slot.put_error(_stamp_s(msg), str(exc))


def take_odometry(
    slot: InputSlot[OdometryInput], msg: Odometry, odom_frame: str, base_frame: str
) -> None:
    """An Odometry of the base driver (pose in ``odom_frame``, twist in ``base_frame``)."""
    q = msg.pose.pose.orientation
    wrong = odometry_frames_error(
        msg.header.frame_id, msg.child_frame_id, (q.x, q.y, q.z, q.w), odom_frame, base_frame
    )
    if wrong is not None:
        slot.put_error(_stamp_s(msg), wrong)
    else:
        slot.put(convert.odometry_from_msg(msg))


def take_joints(
    slot: InputSlot[JointStateInput], msg: JointState, joint_names: Sequence[str]
) -> bool:
    """A JointState; False when it names none of the arm's joints (another device's: ignored)."""
    try:
        joints = convert.joints_from_msg(msg, joint_names)
    except InputError as exc:
        slot.put_error(_stamp_s(msg), str(exc))
        return True
    if joints is None:
        return False
    slot.put(joints)
    return True
