"""``odom`` → ``base_link`` on ``/tf`` from the base odometry, as the Ridgeback's drivers publish it.

On the robot the base's odometry filter (``ekf_localization``) broadcasts this transform with the
odometry's stamp; the simulator bridge does the same with the simulated odometry, stamped in
``/clock`` time, so that the arm's links from ``robot_state_publisher`` (``/joint_states``) and the
base join into one tree rooted at ``odom``.
"""

from __future__ import annotations

import tf2_ros
from geometry_msgs.msg import TransformStamped

from loadshare.io_types import OdometryInput
from loadshare.ros.convert import converter as convert


def odom_transform(
    odom: OdometryInput, odom_frame: str = "odom", base_frame: str = "base_link"
) -> TransformStamped:
    """The transform ``odom_frame`` → ``base_frame`` of one planar odometry reading.

    Stamped exactly as the odometry message (:meth:`loadshare.ros.msg_convert.MessageConverter.time_from_s`
    rounds to the nanosecond; ``rospy.Time.from_sec``, used here before, truncates and could stamp it
    1 ns early).
    """
    return convert.transform_input_to_msg(odom, odom_frame, base_frame)


class OdomTfBroadcaster:
    """Broadcasts ``odom`` → ``base_link`` for each odometry reading (``tf2_ros``)."""

    def __init__(self, odom_frame: str = "odom", base_frame: str = "base_link") -> None:
        self._frames = (odom_frame, base_frame)
        self._broadcaster = tf2_ros.TransformBroadcaster()

    def send(self, odom: OdometryInput) -> None:
        """Publish the transform of ``odom`` on ``/tf``."""
        self._broadcaster.sendTransform(odom_transform(odom, *self._frames))
