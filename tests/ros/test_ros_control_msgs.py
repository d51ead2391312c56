"""control_msgs/FollowJointTrajectory generated at run time: md5sums equal upstream's."""

from __future__ import annotations

import io

import pytest

pytest.importorskip("rospy")

import trajectory_msgs.msg

from loadshare.ros.control_msgs import (
    _packaged_texts,
    follow_joint_trajectory_classes,
    generate_classes,
)

# md5sums of control_msgs 1.5 (ROS 1 noetic), as every ROS 1 client library lists them.
UPSTREAM_MD5 = {
    "JointTolerance": "f544fe9c16cf04547e135dd6063ff5be",
    "FollowJointTrajectoryAction": "bc4f9b743838566551c0390c65f1a248",
    "FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
    "FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
}


def test_generated_follow_joint_trajectory_md5sums_equal_upstream() -> None:
    classes = follow_joint_trajectory_classes()
    assert {name: cls._md5sum for name, cls in classes.items()} == UPSTREAM_MD5
    goal_type = classes["FollowJointTrajectoryActionGoal"]._type
    assert goal_type == "control_msgs/FollowJointTrajectoryActionGoal"


def test_the_generator_reproduces_a_packaged_message_md5() -> None:
    # Regenerating Debian's own JointTrajectory from its text must give Debian's md5sum.
    texts = _packaged_texts()
    own = {"trajectory_msgs/JointTrajectory": texts["trajectory_msgs/JointTrajectory"]}
    deps = {k: v for k, v in texts.items() if k != "trajectory_msgs/JointTrajectory"}
    cls = generate_classes(own, deps, "regen")["trajectory_msgs/JointTrajectory"]
    assert cls._md5sum == trajectory_msgs.msg.JointTrajectory._md5sum


def test_a_goal_round_trips_through_its_wire_format_with_packaged_trajectories() -> None:
    goal_cls = follow_joint_trajectory_classes()["FollowJointTrajectoryActionGoal"]
    goal = goal_cls()
    goal.goal_id.id = "g1"
    goal.goal.trajectory = trajectory_msgs.msg.JointTrajectory(
        joint_names=["a", "b"],
        points=[trajectory_msgs.msg.JointTrajectoryPoint(positions=[1.0, -2.0])],
    )
    buf = io.BytesIO()
    goal.serialize(buf)
    back = goal_cls()
    back.deserialize(buf.getvalue())
    assert back.goal_id.id == "g1"
    assert back.goal.trajectory.joint_names == ["a", "b"]
    assert tuple(back.goal.trajectory.points[0].positions) == (1.0, -2.0)
    assert isinstance(back.goal.trajectory, trajectory_msgs.msg.JointTrajectory)
