"""Conversions between ROS 1 messages and the controller's plain data (:mod:`loadshare.io_types`).

The conversions are :mod:`loadshare.ros.msg_convert`'s, shared with the ROS 2 node; this module gives
them ROS 1's time types (``rospy.Time``, ``rospy.Duration``) and plain lists for sequence fields
(``rospy.numpy_msg`` is broken with numpy ≥ 2.3).
"""

from __future__ import annotations

from typing import Any

import rospy

from loadshare.ros.msg_convert import MessageConverter


class Ros1Converter(MessageConverter):
    """ROS 1's hooks: genpy times (``secs``, ``nsecs``)."""

    def stamp_parts(self, stamp: Any) -> tuple[int, int]:
        """(seconds, nanoseconds) of a ``rospy.Time``."""
        return int(stamp.secs), int(stamp.nsecs)

    def time(self, sec: int, nsec: int) -> rospy.Time:
        """A ``rospy.Time``."""
        return rospy.Time(sec, nsec)

    def duration(self, sec: int, nsec: int) -> rospy.Duration:
        """A ``rospy.Duration``."""
        return rospy.Duration(sec, nsec)


#: Every conversion, with ROS 1's hooks; the nodes call it as ``convert``.
converter = Ros1Converter()
