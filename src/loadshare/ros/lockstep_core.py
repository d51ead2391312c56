"""The robot's side of a lock-step run on ``/clock``, for both ROS versions (no rospy or rclpy here).

A lock-step driver plays the Ridgeback, UR10, FT 300 and LIDAR drivers to a ``loadshare_node``
running on a simulated clock. One control period:

1. publish the sensor messages measured up to time ``t`` (their stamps are measurement times);
2. wait until the node acknowledged each of them on ``~received`` (it publishes one std_msgs/Header
   per input message when it runs on a simulated clock, after storing the message), then publish
   ``/clock = t``. Sensor messages travel on other connections than ``/clock``; without the
   acknowledgement one still in flight would be used a tick late;
3. wait until the node's replies to tick ``t`` arrived: a cmd_vel, the arm command(s) of its mode,
   and the status stamped ``t`` (published last in the node's cycle);
4. the caller advances its world by one period with those commands.

The node cannot tell this from the robot with a simulated clock; the world waits for the controller,
so a run is deterministic (the same as in-process) and never drops a cycle on a busy machine.

:class:`LockstepCore` is that protocol: the bookkeeping of acknowledgements and replies, the
messages it publishes, the tick. :class:`loadshare.ros.lockstep.LockstepDriver` (rospy) and
:class:`loadshare.ros2.lockstep.LockstepDriver` (rclpy) add only their transport: the publishers and
subscriptions, which call :meth:`LockstepCore.send` and the ``on_*`` callbacks.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from loadshare.errors import InputError
from loadshare.io_types import (
    FloatArray,
    JointStateInput,
    OdometryInput,
    ScanInput,
    Status,
    StatusCode,
    WrenchInput,
)
from loadshare.ros.config import NodeConfig, sends_positions, sends_velocity
from loadshare.ros.status_core import status_values

if TYPE_CHECKING:
    from loadshare.ros.msg_convert import MessageConverter

#: Wall time to wait for the node's acknowledgements before ticking anyway [s]. Long on purpose: a
#: node starved of CPU on a loaded machine acknowledges late, and ticking without its
#: acknowledgement would let it use the message a cycle late (issue 13: with 1 s a loaded test run
#: counted 5 messages unacknowledged that the node did receive). Only a message really lost costs
#: this.
RECEIPT_TIMEOUT_S = 30.0

#: Wall time after which a tick re-sends the messages the node has not acknowledged yet [s], and
#: again after each such interval until :data:`RECEIPT_TIMEOUT_S`. A message published before the
#: node's subscriber was connected is lost (issue 13: under load, the first tick's five messages of
#: ``frontal`` over ROS, when a rosbag recorder's subscription had already satisfied the driver's
#: wait for connections); the tick waited 30 s for them and counted them unacknowledged. A
#: re-sent copy is harmless: it carries the same stamp and reaches the node before that tick's
#: /clock, so its input slot keeps one of the two.
RESEND_INTERVAL_S = 1.0


def resolve_node_topic(topic: str, node_name: str) -> str:
    """A controller topic as another node sees it (``~status`` → ``/loadshare_node/status``)."""
    if topic.startswith("~"):
        return "/" + node_name.strip("/") + "/" + topic[1:].lstrip("/")
    return topic


@dataclass(frozen=True)
class TickReply:
    """The controller's answer to one tick.

    Attributes:
        t_s: the tick [s].
        twist_base: (3,) cmd_vel (vx, vy, wz) in base_link.
        joint_velocities_radps: (6,) the last velocity command (None before the first).
        joint_positions_rad: (6,) the last trajectory target (None before the first).
        status: the status' key/value pairs (``code``, ``faults``, ``message``, ...).
        latency_s: wall time from publishing the tick to the cmd_vel's arrival [s].
    """

    t_s: float
    twist_base: FloatArray
    joint_velocities_radps: FloatArray | None
    joint_positions_rad: FloatArray | None
    status: dict[str, str]
    latency_s: float

    @property
    def code(self) -> StatusCode:
        """The status code of the tick."""
        return StatusCode(self.status.get("code", StatusCode.INVALID_INPUT.value))


class LockstepCore:
    """The lock-step protocol over a transport that a subclass provides.

    Args:
        config: the node configuration both sides read (topic names, joint names, arm command).
        convert: the ROS version's conversions (``converter`` of :mod:`loadshare.ros.convert` or
            of :mod:`loadshare.ros2.convert`).
        receipt_timeout_s: wall time to wait for the node's acknowledgements before ticking
            anyway [s] (:data:`RECEIPT_TIMEOUT_S`).
        acknowledged: False for a node on the wall clock (it sends no acknowledgements).

    Subclasses implement :meth:`send` (publish on a named publisher) and may override
    :meth:`is_shutdown`; their subscriptions call :meth:`on_cmd_vel`, :meth:`on_velocity`,
    :meth:`on_trajectory`, :meth:`on_received` and :meth:`on_status`.
    """

    def __init__(
        self,
        config: NodeConfig,
        convert: MessageConverter,
        receipt_timeout_s: float = RECEIPT_TIMEOUT_S,
        acknowledged: bool = True,
        resend_interval_s: float = RESEND_INTERVAL_S,
    ) -> None:
        self.config = config
        self.convert = convert
        self.receipt_timeout_s = float(receipt_timeout_s)
        self.resend_interval_s = float(resend_interval_s)
        self.acknowledged = acknowledged
        self._pending: dict[tuple[str, int], Any] = {}  # key → the message, until acknowledged
        self._given_up: set[tuple[str, int]] = set()
        self.n_unacknowledged = 0  # messages ticked without their acknowledgement
        self.n_late_acknowledged = 0  # of those, acknowledged after all (received, only slow)
        self.n_resent = 0  # copies re-sent while a tick waited for acknowledgements
        self.joint_names = config.ros.joint_names
        self.expect_velocity = sends_velocity(config.ros.arm_command)
        self.expect_trajectory = sends_positions(config.ros.arm_command)
        self._cond = threading.Condition()
        self._n_cmd = self._n_vel = self._n_traj = 0
        self._status_t: float | None = None
        self._status: dict[str, str] = {}
        self._cmd_wall_s = 0.0
        self.twist_base = np.zeros(3)
        self.joint_velocities_radps: FloatArray | None = None
        self.joint_positions_rad: FloatArray | None = None
        self.n_bad_commands = 0

    # ------------------------------------------------------------------ transport
    def send(self, name: str, msg: Any) -> None:
        """Publish ``msg`` on the publisher ``name`` (wrench, scan, odometry, joints, clock, tare)."""
        raise NotImplementedError

    def is_shutdown(self) -> bool:
        """Whether the transport is shutting down (a tick then stops waiting)."""
        return False

    # ------------------------------------------------------------------ replies
    def on_cmd_vel(self, msg: Any) -> None:
        """A cmd_vel (Twist) of the node."""
        with self._cond:
            self.twist_base = self.convert.twist_from_msg(msg)
            self._n_cmd += 1
            self._cmd_wall_s = time.perf_counter()
            self._cond.notify_all()

    def on_velocity(self, msg: Any) -> None:
        """An arm velocity command (Float64MultiArray) of the node."""
        with self._cond:
            try:
                self.joint_velocities_radps = self.convert.joint_velocities_from_msg(
                    msg, len(self.joint_names)
                )
            except InputError:
                self.n_bad_commands += 1
            self._n_vel += 1
            self._cond.notify_all()

    def on_trajectory(self, msg: Any) -> None:
        """An arm trajectory (JointTrajectory; a streamed point or an action goal's) of the node."""
        with self._cond:
            try:
                self.joint_positions_rad = self.convert.joint_positions_from_trajectory(
                    msg, self.joint_names
                )
                if not self.expect_velocity:  # the point's velocities are the only rates sent
                    self.joint_velocities_radps = self.convert.joint_velocities_from_trajectory(
                        msg, self.joint_names
                    )
            except InputError:
                self.n_bad_commands += 1
            self._n_traj += 1
            self._cond.notify_all()

    def on_received(self, msg: Any) -> None:
        """An acknowledgement (std_msgs/Header: frame_id = input name, stamp = its stamp)."""
        key = (msg.frame_id, self.convert.stamp_to_ns(msg.stamp))
        with self._cond:
            if key in self._given_up:
                self._given_up.discard(key)
                self.n_late_acknowledged += 1
            self._pending.pop(key, None)
            self._cond.notify_all()

    def on_status(self, msg: Any) -> None:
        """The node's ``~status`` (DiagnosticArray), published last in its cycle."""
        with self._cond:
            self._status_t = self.convert.stamp_to_s(msg.header.stamp)
            self._status = status_values(msg)
            self._cond.notify_all()

    # ------------------------------------------------------------------ publishing
    def publish(self, name: str, msg: Any) -> None:
        """Publish a raw message on ``name`` (an input name, or ``tare``).

        The next :meth:`tick` waits until the node acknowledged it.
        """
        if self.acknowledged:
            with self._cond:
                self._pending[(name, self.convert.stamp_to_ns(msg.header.stamp))] = msg
        self.send(name, msg)

    def publish_wrench(self, wrench: WrenchInput, frame: str = "ft_sensor") -> None:
        """Publish one FT reading as the FT 300 driver does."""
        self.publish("wrench", self.convert.wrench_input_to_msg(wrench, frame))

    def publish_scan(self, scan: ScanInput, frame: str = "laser") -> None:
        """Publish one LaserScan."""
        self.publish("scan", self.convert.scan_input_to_msg(scan, frame))

    def publish_odometry(self, odom: OdometryInput) -> None:
        """Publish one base odometry message."""
        ros = self.config.ros
        msg = self.convert.odometry_input_to_msg(odom, ros.odom_frame, ros.base_frame)
        self.publish("odometry", msg)

    def publish_joints(self, joints: JointStateInput) -> None:
        """Publish the arm's joint states."""
        self.publish("joints", self.convert.joints_input_to_msg(joints, self.joint_names))

    def publish_tare(self, wrench_ft: FloatArray, stamp_s: float, frame: str = "ft_sensor") -> None:
        """Ask the node to tare with this reading (e.g. the mean of a zeroing phase)."""
        self.publish("tare", self.convert.wrench_to_msg(wrench_ft, frame, stamp_s))

    def publish_clock(self, t_s: float) -> None:
        """Publish ``/clock`` without waiting for anything."""
        self.send("clock", self.convert.clock_msg(t_s))

    # ------------------------------------------------------------------ the tick
    def tick(self, t_s: float, timeout_s: float = 5.0) -> TickReply | None:
        """Publish ``/clock = t_s`` and wait for the controller's replies to it.

        Returns:
            The replies, or None when they did not all arrive within ``timeout_s`` (wall clock); the
            caller then keeps the last commands.
        """
        receipts_by = time.monotonic() + self.receipt_timeout_s
        resend_at = time.monotonic() + self.resend_interval_s
        while True:
            until = min(receipts_by, resend_at)
            with self._cond:
                while self._pending and time.monotonic() < until and not self.is_shutdown():
                    self._cond.wait(max(0.0, min(until - time.monotonic(), 0.1)))
                if not self._pending or time.monotonic() >= receipts_by or self.is_shutdown():
                    break
                resend = [(key[0], msg) for key, msg in self._pending.items()]
            for name, msg in resend:  # outside the lock: the receipts' callbacks need it
                self.send(name, msg)
            self.n_resent += len(resend)
            resend_at = time.monotonic() + self.resend_interval_s
        with self._cond:
            if self._pending:
                self.n_unacknowledged += len(self._pending)
                self._given_up |= set(self._pending)
                self._pending.clear()
            self._n_cmd = self._n_vel = self._n_traj = 0
        wall0 = time.perf_counter()
        self.publish_clock(t_s)
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._complete(t_s):
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self.is_shutdown():
                    return None
                self._cond.wait(min(remaining, 0.1))
            return TickReply(
                t_s=t_s,
                twist_base=self.twist_base.copy(),
                joint_velocities_radps=None
                if self.joint_velocities_radps is None
                else self.joint_velocities_radps.copy(),
                joint_positions_rad=None
                if self.joint_positions_rad is None
                else self.joint_positions_rad.copy(),
                status=dict(self._status),
                latency_s=max(self._cmd_wall_s - wall0, 0.0),
            )

    def _complete(self, t_s: float) -> bool:
        if self._n_cmd < 1 or self._status_t is None or abs(self._status_t - t_s) > 1e-6:
            return False
        if self.expect_velocity and self._n_vel < 1:
            return False
        if self.expect_trajectory and self._n_traj < 1:
            # On a stop without any joint measurement the node publishes no trajectory point.
            code = self._status.get("code", "")
            return code in {c.value for c in StatusCode} and Status(code=StatusCode(code)).is_fault
        return True
