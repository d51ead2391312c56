"""``loadshare ros2-demo``: a scenario over ROS 2 equals the in-process run; its TF tree resolves."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from loadshare.kinematics import RobotModel
from loadshare.ros.config import load_node_config
from loadshare.ros2 import qos
from loadshare.ros2.demo import ros2_demo
from loadshare.ros2.env import default_config_path
from loadshare.rotations import matrix_from_quat
from loadshare.sim.runner import run_scenario
from loadshare.tf_tree import robot_tf_tree

# what names a frame, and the QoS to hear it with
NAMING = {
    "/robotiq_ft_wrench": (WrenchStamped, qos.SENSOR),
    "/front/scan": (LaserScan, qos.SENSOR),
    "/loadshare_node/f_ext": (WrenchStamped, qos.COMMAND),
    "/loadshare_node/f_obs": (WrenchStamped, qos.COMMAND),
    "/loadshare_node/costmap": (OccupancyGrid, qos.LATCHED),
    "/loadshare_node/status": (DiagnosticArray, qos.STATUS),
}


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _matrix(tf: Any) -> np.ndarray:
    T = np.eye(4)
    r, p = tf.transform.rotation, tf.transform.translation
    T[:3, :3] = matrix_from_quat((r.x, r.y, r.z, r.w))
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def test_ros2_demo_frontal_stops_short_of_the_box_exactly_like_the_in_process_run(
    ros2_session: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a TF listener on the run's domain: the bridge publishes the robot's tree, as the robot does
    tf: list[TFMessage] = []
    tf_static: list[TFMessage] = []
    description: list[String] = []
    joints: list[JointState] = []
    named: set[str] = set()
    listener = rclpy.create_node("loadshare_tf_listener")
    listener.create_subscription(TFMessage, "/tf", tf.append, qos.TF)
    listener.create_subscription(TFMessage, "/tf_static", tf_static.append, qos.LATCHED)
    listener.create_subscription(String, "/robot_description", description.append, qos.LATCHED)
    listener.create_subscription(JointState, "/joint_states", joints.append, qos.SENSOR)
    for topic, (cls, profile) in NAMING.items():
        listener.create_subscription(
            cls,
            topic,
            lambda m: named.add(m.header.frame_id) if m.header.frame_id else None,
            profile,
        )
    executor = SingleThreadedExecutor()
    executor.add_node(listener)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        metrics = ros2_demo(
            "frontal",
            json=True,
            out_dir=tmp_path / "demo",
            domain_id=int(ros2_session["ROS_DOMAIN_ID"]),
        )
    finally:
        stop.set()
        spinner.join()
        executor.shutdown()
        listener.destroy_node()
    assert capsys.readouterr().out == ""  # json=True: stdout stays free for the caller's JSON
    # the in-process run with the nodes' own controller parameters (the shipped thing.yaml)
    local = run_scenario("frontal", load_node_config(default_config_path()).controller).metrics
    assert metrics["transport"] == "ros2"
    assert metrics["ros2_missed_ticks"] == 0 and metrics["ros2_unacknowledged"] == 0
    assert not metrics["collided"] and metrics["contacts"] == 0
    assert metrics["final_base_clearance_m"] > 0.0 and metrics["final_base_speed_mps"] < 0.01
    # Lock-step on /clock: the same run as in-process, to rounding.
    for key in ("min_clearance_m", "final_base_clearance_m", "distance_m", "final_base_speed_mps"):
        assert metrics[key] == pytest.approx(local[key], abs=1e-8), key
    assert metrics["final_base_pose_odom"] == pytest.approx(local["final_base_pose_odom"], abs=1e-8)
    assert metrics["ros2_latency_ms_p50"] > 0.0
    assert (tmp_path / "demo" / "recording.npz").is_file()
    # /tf: one odom → base_link per odometry message (50 Hz); the last one is where the base stood
    transforms = [t for m in tf for t in m.transforms]
    odom = [t for t in transforms if (t.header.frame_id, t.child_frame_id) == ("odom", "base_link")]
    # counted from the first one this listener received: DDS discovery between two processes
    # may take a few seconds of the run (849 of 1000 arrived once, the first at t = 3.2 s)
    first_s = min(_stamp_ns(t.header.stamp) for t in odom) * 1e-9
    assert first_s <= 0.5 * metrics["duration_s"]
    assert len(odom) >= 0.9 * 50 * (metrics["duration_s"] - first_s)
    last = max(odom, key=lambda t: _stamp_ns(t.header.stamp))
    xy = np.array([last.transform.translation.x, last.transform.translation.y])
    np.testing.assert_allclose(xy, metrics["final_base_pose_odom"][:2], atol=0.005)
    # robot_state_publisher's part: the description, the fixed frames latched, the arm per joint state
    tree = robot_tf_tree()
    assert description and description[-1].data == tree_description()
    static = {t.child_frame_id: t for m in tf_static for t in m.transforms}
    assert set(static) == {j.child for j in tree.fixed}
    parents = {t.child_frame_id: t.header.frame_id for t in transforms} | {
        c: t.header.frame_id for c, t in static.items()
    }
    # every frame that any message named resolves to odom
    assert {"ft_sensor", "laser", "base_link", "odom"} <= named
    for frame in named | {"grasp", "board", "board_end", "rear_laser", "tool0"}:
        f, hops = frame, 0
        while f != "odom" and hops < 30:
            f, hops = parents[f], hops + 1
        assert f == "odom", frame
    # base_link → ft_sensor at a joint state equals the kinematics (Pinocchio, the same URDF)
    js = joints[len(joints) // 2]
    arm = {
        t.child_frame_id: t
        for t in transforms
        if _stamp_ns(t.header.stamp) == _stamp_ns(js.header.stamp) and t.header.frame_id != "odom"
    }
    assert set(arm) == {j.child for j in tree.moving}
    by_child = arm | static
    T, frame = np.eye(4), "ft_sensor"
    while frame != "base_link":
        T, frame = _matrix(by_child[frame]) @ T, by_child[frame].header.frame_id
    q = np.array([dict(zip(js.name, js.position, strict=True))[n] for n in tree.moving_joint_names])
    np.testing.assert_allclose(T, RobotModel().frame_pose_base(q, "ft_sensor"), atol=1e-9)


def tree_description() -> str:
    from loadshare.tf_tree import ros_robot_description

    return ros_robot_description()
