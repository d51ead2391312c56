"""robot_state_publisher's work on ROS 2: ``/robot_description``, ``/tf_static`` and the arm on ``/tf``.

The ROS 1 side runs Debian's ``robot_state_publisher`` on ``robot_description``; ROS 2's is a C++
package with no wheel, so the simulator bridge publishes what it would, from the same tree
(:mod:`loadshare.tf_tree`, the robot_state_publisher convention): the URDF rooted at ``base_link``
on ``/robot_description`` (std_msgs/String, transient local, as ROS 2's robot_state_publisher
publishes it), the fixed joints once on ``/tf_static`` (transient local, tf2's static QoS), the arm's
joints on ``/tf`` with each joint state, and ``odom`` → ``base_link`` with each odometry, as the
base's EKF does. All stamps are the messages' own (``/clock`` time in a simulation).
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from loadshare.io_types import JointStateInput, OdometryInput
from loadshare.kinematics import ARM_JOINT_NAMES
from loadshare.params import RobotParams
from loadshare.ros2 import qos
from loadshare.ros2.convert import converter as convert
from loadshare.tf_tree import TfTree, ros_robot_description


class RobotStatePublisher:
    """Publishes the robot's TF tree and description on ``node``.

    Args:
        node: the rclpy node to publish from.
        robot: the robot parameters of the description (the node configuration's).
        odom_frame, base_frame: the frames of the odometry transform.
    """

    def __init__(
        self,
        node: Node,
        robot: RobotParams,
        odom_frame: str = "odom",
        base_frame: str = "base_link",
    ) -> None:
        self.description = ros_robot_description(robot)
        self.tree = TfTree.from_urdf_text(self.description)
        self._frames = (odom_frame, base_frame)
        self.tf_pub: Any = node.create_publisher(TFMessage, "/tf", qos.TF)
        self.static_pub: Any = node.create_publisher(TFMessage, "/tf_static", qos.LATCHED)
        self.description_pub: Any = node.create_publisher(String, "/robot_description", qos.LATCHED)
        self.description_pub.publish(String(data=self.description))
        self.static_pub.publish(
            TFMessage(
                transforms=[convert.transform_to_msg(t, 0.0) for t in self.tree.static_transforms()]
            )
        )

    def send_joints(self, joints: JointStateInput) -> None:
        """The arm's links at this joint state (controller order: the URDF's joints), stamped with it."""
        q = dict(zip(ARM_JOINT_NAMES, (float(v) for v in joints.positions_rad), strict=True))
        transforms = self.tree.moving_transforms(q)
        self.tf_pub.publish(
            TFMessage(transforms=[convert.transform_to_msg(t, joints.stamp_s) for t in transforms])
        )

    def send_odometry(self, odom: OdometryInput) -> None:
        """``odom`` → ``base_link`` of this odometry reading, stamped with it."""
        tf = convert.transform_input_to_msg(odom, *self._frames)
        self.tf_pub.publish(TFMessage(transforms=[tf]))
