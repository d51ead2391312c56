"""The TF tree over a real master: ``roslaunch loadshare sim.launch`` (robot_state_publisher from
``robot_description``, the bridge's odom → base_link) resolves, with tf2's Python API, every frame
that any message names, and robot_state_publisher's transforms equal :mod:`loadshare.tf_tree`'s."""

from __future__ import annotations

import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from loadshare.ros.master import RosMaster, start_process, stop_process

rospy = pytest.importorskip("rospy")
tf2_ros = pytest.importorskip("tf2_ros", reason="Debian python3-tf2-ros not installed")
if not Path("/usr/lib/robot_state_publisher/robot_state_publisher").exists():
    pytest.skip("Debian ros-robot-state-publisher not installed", allow_module_level=True)

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry  # noqa: E402
from sensor_msgs.msg import JointState, LaserScan  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from loadshare.kinematics import ARM_JOINT_NAMES  # noqa: E402
from loadshare.rotations import matrix_from_quat  # noqa: E402
from loadshare.tf_tree import robot_tf_tree  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning")

SCENARIO = textwrap.dedent("""\
    description: frontal, shortened, for the TF test
    duration_s: 6.0
    world:
      obstacles:
        - {name: box, shape: box, position_m: [2.5, 0.0], size_m: [0.356, 0.356, 0.6]}
    human:
      model: force_profile
      frame: robot
      segments:
        - {kind: step, start_s: 0.5, force_n: [6.0, 0.0, 0.0]}
    """)
TOPICS = {
    "/robotiq_ft_wrench": WrenchStamped,
    "/front/scan": LaserScan,
    "/odometry/filtered": Odometry,
    "/joint_states": JointState,
    "/loadshare_node/f_ext": WrenchStamped,
    "/loadshare_node/f_obs": WrenchStamped,
    "/loadshare_node/costmap": OccupancyGrid,
    "/loadshare_node/status": DiagnosticArray,
}


def _rviz_topics() -> set[str]:
    import yaml

    from loadshare.ros.package import shipped_dir

    config = yaml.safe_load((shipped_dir("config") / "loadshare.rviz").read_text())
    return {d["Topic"] for d in config["Visualization Manager"]["Displays"] if d.get("Topic")}


RVIZ_TOPICS = _rviz_topics()


def _matrix(tf: Any) -> np.ndarray:
    T = np.eye(4)
    r, p = tf.transform.rotation, tf.transform.translation
    T[:3, :3] = matrix_from_quat((r.x, r.y, r.z, r.w))
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def test_sim_launch_resolves_every_frame_any_message_names_and_matches_the_urdf_tree(
    ros_master: RosMaster, ros_node: None, tmp_path: Path
) -> None:
    scenario = tmp_path / "tf_frontal.yaml"
    scenario.write_text(SCENARIO)
    buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
    # The buffer is fed by hand, not by a tf2_ros.TransformListener: the listener clears its buffer
    # when this process's ROS clock jumps back, and the shared master's /clock still stood at the
    # end of an earlier test's run when this one started (CI: "Detected jump back in time of
    # 18.98 s. Clearing TF buffer", then odom -> ft_sensor missing).

    def feed(static: bool) -> Any:
        def cb(msg: Any) -> None:
            for t in msg.transforms:
                if static:
                    buffer.set_transform_static(t, "test")
                else:
                    buffer.set_transform(t, "test")
        return cb

    feeds = [rospy.Subscriber("/tf", TFMessage, feed(False), queue_size=1000),
             rospy.Subscriber("/tf_static", TFMessage, feed(True), queue_size=100)]
    lock = threading.Lock()
    named: dict[str, tuple[str, Any]] = {}  # frame -> (topic, a stamp it was named at)
    joints: list[JointState] = []
    arm_tf_stamps: set[Any] = set()  # the stamps robot_state_publisher sent the arm's links at

    def on_tf(msg: Any) -> None:
        with lock:
            arm_tf_stamps.update(t.header.stamp for t in msg.transforms if t.child_frame_id == "wrist_3_link")

    def on(topic: str) -> Any:
        def cb(msg: Any) -> None:
            with lock:
                frames = [msg.header.frame_id, getattr(msg, "child_frame_id", "")]
                for f in frames:  # the first stamp of each frame after 1 s, well inside the run
                    if f and f not in named and msg.header.stamp > rospy.Time(1, 0):
                        named[f] = (topic, msg.header.stamp)
                if isinstance(msg, JointState) and len(joints) < 50:
                    joints.append(msg)
        return cb

    subs = [rospy.Subscriber(t, cls, on(t)) for t, cls in TOPICS.items()]
    subs.append(rospy.Subscriber("/tf", TFMessage, on_tf))
    launch = start_process(
        [sys.executable, "-c", "import roslaunch; roslaunch.main()", "loadshare", "sim.launch",
         f"scenario:={scenario}", f"out:={tmp_path / 'out'}", "realtime_factor:=1"],
        ros_master.env, tmp_path / "roslaunch.log")
    try:
        published: set[str] = set()
        deadline = time.monotonic() + 300.0
        while time.monotonic() < deadline and launch.poll() is None:  # the run ends by itself
            if not published:
                with lock:
                    if len(joints) >= 50:  # under way: every node is up
                        published = {t for t, _ in rospy.get_published_topics()}
            time.sleep(0.2)
        assert launch.poll() is not None, "sim.launch did not finish in 300 s"
        log = (tmp_path / "roslaunch.log").read_text(errors="replace")[-3000:]
        assert {"ft_sensor", "laser", "odom", "base_link"} <= set(named), log
        assert rospy.get_param("/robot_description").lstrip().startswith("<?xml")
        assert published >= RVIZ_TOPICS, RVIZ_TOPICS - published
        # The clock has stopped: look up what the buffer holds, without waiting (timeout 0).
        zero = rospy.Duration(0)
        for frame, (topic, stamp) in named.items():
            assert buffer.can_transform("odom", frame, stamp, zero), (
                frame, topic, stamp.to_sec(), buffer.all_frames_as_yaml(), log)
        for frame in ("grasp", "board", "board_end", "rear_laser", "tool0", "wrist_3_link"):
            assert buffer.can_transform("odom", frame, rospy.Time(0), zero), frame
        # robot_state_publisher's chain base_link -> ft_sensor at a joint state equals ours (at a
        # state it published: it throttles to its publish_frequency, 50 Hz, and tf2 interpolates).
        js = next(j for j in reversed(joints) if j.header.stamp in arm_tf_stamps)
        q = dict(zip(js.name, js.position, strict=True))
        got = _matrix(buffer.lookup_transform("base_link", "ft_sensor", js.header.stamp, zero))
        tree = robot_tf_tree()
        by_child = {c: (p, x, r) for p, c, x, r in tree.static_transforms() + tree.moving_transforms(q)}
        T, frame = np.eye(4), "ft_sensor"
        while frame != "base_link":
            parent, xyz, quat = by_child[frame]
            step = np.eye(4)
            step[:3, :3], step[:3, 3] = matrix_from_quat(quat), xyz
            T, frame = step @ T, parent
        assert set(js.name) == set(ARM_JOINT_NAMES)
        np.testing.assert_allclose(got, T, atol=1e-9)
    finally:
        for s in subs:
            s.unregister()
        for f in feeds:
            f.unregister()
        stop_process(launch)
