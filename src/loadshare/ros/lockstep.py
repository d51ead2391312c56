"""The robot's side of a lock-step run on ``/clock`` over ROS 1 (rospy).

A :class:`LockstepDriver` is what the simulator bridge (and the tests and the benchmark) use to play
the Ridgeback, UR10, FT 300 and LIDAR drivers to a ``loadshare_node`` running with ``use_sim_time``.
The protocol (publish the sensor messages, wait for their acknowledgements on ``~received``, tick
``/clock``, wait for the replies) is :class:`loadshare.ros.lockstep_core.LockstepCore`, shared with
ROS 2; this module is its rospy transport (TCP_NODELAY publishers and subscribers), and plays the
FollowJointTrajectory action server's goal topic in ``action`` mode.
"""

from __future__ import annotations

import time
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64MultiArray, Header
from trajectory_msgs.msg import JointTrajectory

from loadshare.ros.config import NodeConfig
from loadshare.ros.control_msgs import follow_joint_trajectory_classes
from loadshare.ros.convert import converter as convert
from loadshare.ros.lockstep_core import RECEIPT_TIMEOUT_S, LockstepCore
from loadshare.ros.lockstep_core import TickReply as TickReply  # re-exported
from loadshare.ros.lockstep_core import resolve_node_topic as resolve_node_topic  # re-exported
from loadshare.ros.master import RosError


class LockstepDriver(LockstepCore):
    """Publishes the drivers' topics and ``/clock``, and collects the controller's replies (rospy).

    Args:
        config: the node configuration both sides read (topic names, joint names, arm command).
        controller_node: the controller's node name (its private topics are resolved under it).
        receipt_timeout_s: wall time to wait for the node's acknowledgements before ticking
            anyway [s] (:data:`loadshare.ros.lockstep_core.RECEIPT_TIMEOUT_S`).
        acknowledged: False for a node on the wall clock (it sends no acknowledgements).
    """

    def __init__(
        self,
        config: NodeConfig,
        controller_node: str = "/loadshare_node",
        receipt_timeout_s: float = RECEIPT_TIMEOUT_S,
        acknowledged: bool = True,
    ) -> None:
        super().__init__(config, convert, receipt_timeout_s, acknowledged)
        topics = config.ros.topics
        nd = {"tcp_nodelay": True}
        self.pubs: dict[str, rospy.Publisher] = {
            "wrench": rospy.Publisher(topics.wrench, WrenchStamped, queue_size=100, **nd),
            "scan": rospy.Publisher(topics.scan, LaserScan, queue_size=10, **nd),
            "odometry": rospy.Publisher(topics.odometry, Odometry, queue_size=100, **nd),
            "joints": rospy.Publisher(topics.joint_states, JointState, queue_size=100, **nd),
            "clock": rospy.Publisher("/clock", Clock, queue_size=10, **nd),
            "tare": rospy.Publisher(
                resolve_node_topic(topics.tare_wrench, controller_node),
                WrenchStamped,
                queue_size=10,
                **nd,
            ),
        }
        self.subs = [
            rospy.Subscriber(topics.cmd_vel, Twist, self.on_cmd_vel, queue_size=100, **nd),
            rospy.Subscriber(
                resolve_node_topic(topics.status, controller_node),
                DiagnosticArray,
                self.on_status,
                queue_size=100,
                **nd,
            ),
        ]
        if acknowledged:
            self.subs.append(
                rospy.Subscriber(
                    resolve_node_topic(topics.received, controller_node),
                    Header,
                    self.on_received,
                    queue_size=1000,
                    **nd,
                )
            )
        if self.expect_velocity:
            self.subs.append(
                rospy.Subscriber(
                    topics.arm_velocity, Float64MultiArray, self.on_velocity, queue_size=100, **nd
                )
            )
        if config.ros.arm_command in ("position", "both"):
            self.subs.append(
                rospy.Subscriber(
                    topics.arm_trajectory,
                    JointTrajectory,
                    self.on_trajectory,
                    queue_size=100,
                    **nd,
                )
            )
        if config.ros.arm_command == "action":
            goal_cls = follow_joint_trajectory_classes()["FollowJointTrajectoryActionGoal"]
            self.subs.append(
                rospy.Subscriber(
                    topics.arm_action.rstrip("/") + "/goal",
                    goal_cls,
                    self._on_goal,
                    queue_size=100,
                    **nd,
                )
            )

    def _on_goal(self, msg: Any) -> None:
        """A FollowJointTrajectory goal, as the UR driver's action server receives it."""
        self.on_trajectory(msg.goal.trajectory)

    def send(self, name: str, msg: Any) -> None:
        """Publish on the rospy publisher ``name``."""
        self.pubs[name].publish(msg)

    def is_shutdown(self) -> bool:
        """rospy is shutting down."""
        return bool(rospy.is_shutdown())

    def wait_for_controller(self, timeout_s: float = 30.0) -> None:
        """Block until the controller node is connected both ways.

        Raises:
            RosError: not connected within ``timeout_s`` (wall clock).
        """
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if all(p.get_num_connections() > 0 for p in self.pubs.values()) and all(
                s.get_num_connections() > 0 for s in self.subs
            ):
                return
            time.sleep(0.02)
        missing = [n for n, p in self.pubs.items() if p.get_num_connections() == 0]
        missing += [s.name for s in self.subs if s.get_num_connections() == 0]
        raise RosError(
            f"controller node not connected after {timeout_s:.0f} s: "
            f"no peer on {', '.join(missing)}"
        )

    def close(self) -> None:
        """Unregister publishers and subscribers."""
        for p in self.pubs.values():
            p.unregister()
        for s in self.subs:
            s.unregister()
