"""Conversions between ROS 2 messages and the controller's plain data (:mod:`loadshare.io_types`).

The conversions are :mod:`loadshare.ros.msg_convert`'s, shared with the ROS 1 node; this module gives
them ROS 2's: ``builtin_interfaces/Time`` and ``Duration`` (``sec``, ``nanosec``) and ``array.array``
sequence fields set from bytes (what makes a 1081-beam scan cheap; LaserScan ranges as float32, as on
the wire).
"""

from __future__ import annotations

import array
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time

from loadshare.io_types import FloatArray
from loadshare.ros.msg_convert import MessageConverter


class Ros2Converter(MessageConverter):
    """ROS 2's hooks: builtin_interfaces times, ``array.array`` sequences."""

    def stamp_parts(self, stamp: Any) -> tuple[int, int]:
        """(seconds, nanoseconds) of a ``builtin_interfaces/Time``."""
        return int(stamp.sec), int(stamp.nanosec)

    def time(self, sec: int, nsec: int) -> Time:
        """A ``builtin_interfaces/Time``."""
        return Time(sec=sec, nanosec=nsec)

    def duration(self, sec: int, nsec: int) -> Duration:
        """A ``builtin_interfaces/Duration``."""
        return Duration(sec=sec, nanosec=nsec)

    def doubles(self, values: FloatArray | Sequence[float]) -> array.array[float]:
        """A ``float64[]`` field from bytes."""
        return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())

    def float32s(self, values: FloatArray | Sequence[float]) -> array.array[float]:
        """A ``float32[]`` field from bytes."""
        return array.array("f", np.ascontiguousarray(values, dtype=np.float32).tobytes())

    def int8s(self, values: np.ndarray) -> array.array[int]:
        """An ``int8[]`` field from bytes."""
        return array.array("b", np.ascontiguousarray(values, dtype=np.int8).tobytes())


#: Every conversion, with ROS 2's hooks; the nodes call it as ``convert``.
converter = Ros2Converter()
