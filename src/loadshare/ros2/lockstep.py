"""The robot's side of a lock-step run on ``/clock`` over ROS 2 (rclpy).

The protocol (publish the sensor messages, wait for their acknowledgements on ``~/received``, tick
``/clock``, wait for the replies) is :class:`loadshare.ros.lockstep_core.LockstepCore`, shared with
ROS 1; :class:`LockstepDriver` is its rclpy transport: a node spun by its own executor thread, sensor
topics with the sensor-data QoS as drivers publish them. It is the
:class:`~loadshare.ros.sim_core.LockstepPort` of the ROS 2 simulator bridge, and the "driver side"
of the interop tests. It publishes the robot's TF tree as the robot's drivers and
robot_state_publisher do (:mod:`loadshare.ros2.state_publisher`: ``/robot_description``,
``/tf_static``, and on ``/tf`` the arm's links with each joint state and ``odom`` → ``base_link`` with
each odometry; tf2_msgs is generated at set-up). With ``ros.arm_command: action`` it is the UR
driver's FollowJointTrajectory action server (control_msgs, generated at set-up): each goal is the
tick's arm command, accepted and reported successful at once.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.action import ActionServer, GoalResponse
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from loadshare.io_types import JointStateInput, OdometryInput
from loadshare.ros.config import NodeConfig
from loadshare.ros.lockstep_core import RECEIPT_TIMEOUT_S, LockstepCore
from loadshare.ros.lockstep_core import resolve_node_topic as resolve_node_topic  # re-exported
from loadshare.ros2 import qos
from loadshare.ros2.controller_node import NODE_NAME
from loadshare.ros2.convert import converter as convert
from loadshare.ros2.env import Ros2Error
from loadshare.ros2.state_publisher import RobotStatePublisher


class LockstepDriver(LockstepCore):
    """Publishes the drivers' topics and ``/clock``, and collects the controller's replies (rclpy).

    Args:
        config: the node configuration both sides read.
        controller_node: the controller's node name.
        receipt_timeout_s: wall time to wait for the controller's acknowledgements [s]
            (:data:`loadshare.ros.lockstep_core.RECEIPT_TIMEOUT_S`).
        acknowledged: False for a controller on the wall clock (no acknowledgements).
        node_name: this node's name.
        state_publisher: also publish the robot's TF tree and description
            (:class:`~loadshare.ros2.state_publisher.RobotStatePublisher`), as the robot does.
    """

    def __init__(
        self,
        config: NodeConfig,
        controller_node: str = NODE_NAME,
        receipt_timeout_s: float = RECEIPT_TIMEOUT_S,
        acknowledged: bool = True,
        node_name: str = "loadshare_sim",
        state_publisher: bool = True,
    ) -> None:
        super().__init__(config, convert, receipt_timeout_s, acknowledged)
        self.controller_node = "/" + controller_node.strip("/")
        self.node = Node(node_name)
        t, n = config.ros.topics, self.node
        own = self.controller_node
        self.pubs: dict[str, Any] = {
            "wrench": n.create_publisher(WrenchStamped, t.wrench, qos.SENSOR),
            "scan": n.create_publisher(LaserScan, t.scan, qos.SENSOR),
            "odometry": n.create_publisher(Odometry, t.odometry, qos.SENSOR),
            "joints": n.create_publisher(JointState, t.joint_states, qos.SENSOR),
            "clock": n.create_publisher(Clock, "/clock", qos.CLOCK),
            "tare": n.create_publisher(
                WrenchStamped, resolve_node_topic(t.tare_wrench, own), qos.COMMAND
            ),
        }
        # robot_state_publisher's work (no wheel): /robot_description, /tf_static, the arm's links
        # and odom → base_link on /tf, as the robot's drivers publish them
        self.state_publisher: RobotStatePublisher | None = None
        if state_publisher:
            self.state_publisher = RobotStatePublisher(
                n, config.controller.robot, config.ros.odom_frame, config.ros.base_frame
            )
        self.sub_topics = [t.cmd_vel, resolve_node_topic(t.status, own)]
        self.subs = [
            n.create_subscription(Twist, t.cmd_vel, self.on_cmd_vel, qos.COMMAND),
            n.create_subscription(
                DiagnosticArray, resolve_node_topic(t.status, own), self.on_status, qos.STATUS
            ),
        ]
        if acknowledged:
            topic = resolve_node_topic(t.received, own)
            self.sub_topics.append(topic)
            self.subs.append(n.create_subscription(Header, topic, self.on_received, qos.RECEIPTS))
        if self.expect_velocity:
            self.sub_topics.append(t.arm_velocity)
            self.subs.append(
                n.create_subscription(
                    Float64MultiArray, t.arm_velocity, self.on_velocity, qos.COMMAND
                )
            )
        if config.ros.arm_command in ("position", "both"):
            self.sub_topics.append(t.arm_trajectory)
            self.subs.append(
                n.create_subscription(
                    JointTrajectory, t.arm_trajectory, self.on_trajectory, qos.COMMAND
                )
            )
        self.action_server: ActionServer | None = None
        self.n_goals = 0
        self.last_goal: Any = None
        if config.ros.arm_command == "action":
            from loadshare.ros2.controller_node import follow_joint_trajectory_type

            self._action_type = follow_joint_trajectory_type()
            self.action_server = ActionServer(
                n,
                self._action_type,
                t.arm_action,
                execute_callback=self._execute_goal,
                goal_callback=self._on_goal,
            )
        self._clients = {
            name: n.create_client(srv, f"{own}/{name}")
            for name, srv in (("reset", Trigger), ("tare", Trigger), ("enable", SetBool))
        }
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="loadshare-lockstep", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    # ------------------------------------------------------------------ transport
    def send(self, name: str, msg: Any) -> None:
        """Publish on the rclpy publisher ``name``."""
        self.pubs[name].publish(msg)

    def _on_goal(self, goal: Any) -> GoalResponse:
        """A FollowJointTrajectory goal: the arm command of this tick."""
        with self._cond:
            self.n_goals += 1
            self.last_goal = goal
        self.on_trajectory(goal.trajectory)
        return GoalResponse.ACCEPT

    def _execute_goal(self, goal_handle: Any) -> Any:
        goal_handle.succeed()
        result = self._action_type.Result()
        result.error_code = result.SUCCESSFUL
        return result

    def publish_odometry(self, odom: OdometryInput) -> None:
        """Publish one base odometry message."""
        super().publish_odometry(odom)
        if self.state_publisher is not None:
            self.state_publisher.send_odometry(odom)

    def publish_joints(self, joints: JointStateInput) -> None:
        """Publish the arm's joint states."""
        super().publish_joints(joints)
        if self.state_publisher is not None:
            self.state_publisher.send_joints(joints)

    def call(self, service: str, request: Any, timeout_s: float = 30.0) -> Any:
        """Call one of the controller's services (``reset``, ``tare``, ``enable``) and wait.

        The clients exist from the start, so that the server has discovered them by the time of the
        call (a response to a client the server has not matched yet is lost).

        Raises:
            Ros2Error: the service did not appear or answer within ``timeout_s``.
        """
        client = self._clients[service]
        name = client.srv_name
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise Ros2Error(f"service {name} of the controller did not appear")
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        if not future.done():
            raise Ros2Error(f"service {name} did not answer within {timeout_s:.0f} s")
        return future.result()

    def wait_for_controller(self, timeout_s: float = 30.0) -> None:
        """Block until the controller is matched on every topic both ways.

        Raises:
            Ros2Error: not matched within ``timeout_s`` (wall clock), naming the topics.
        """
        deadline = time.monotonic() + timeout_s
        missing: list[str] = []
        while time.monotonic() < deadline:
            missing = [k for k, p in self.pubs.items() if p.get_subscription_count() == 0]
            missing += [t for t in self.sub_topics if self.node.count_publishers(t) == 0]
            if self.action_server is not None:
                goals = self.config.ros.topics.arm_action.rstrip("/") + "/_action/send_goal"
                if self.node.count_clients(goals) == 0:
                    missing.append(goals)
            if not missing:
                return
            time.sleep(0.02)
        raise Ros2Error(
            f"controller node not matched after {timeout_s:.0f} s: no peer on {', '.join(missing)}"
        )

    def close(self) -> None:
        """Stop the executor thread and destroy the node."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._executor.shutdown()
        if self.action_server is not None:
            self.action_server.destroy()
        self.node.destroy_node()
