"""End to end on a real rosmaster: simulator bridge and controller node as processes; bags.

The run over ROS must reproduce the in-process run of the same scenario and seed: the transport
changes nothing but float32 LaserScan ranges and nanosecond stamps, and the lock-step protocol
(acknowledged sensor messages before each /clock tick) keeps every message in its cycle.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rospy")

import rosbag

from loadshare.report.export import export_bag
from loadshare.ros.config import load_node_config
from loadshare.ros.demo import bag_topics, record_bag_process
from loadshare.ros.master import RosMaster, stop_process
from loadshare.sim.runner import run_scenario
from loadshare.sim.scenario import load_scenario

# rospy's threads call the deprecated Condition.notifyAll
pytestmark = pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning")

Spawn = Callable[..., subprocess.Popen[bytes]]


def _wait(proc: subprocess.Popen[bytes], timeout_s: float) -> int:
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        stop_process(proc)
        pytest.fail(f"process {proc.args} did not finish within {timeout_s} s")


def test_frontal_over_ros_stops_before_the_box_like_the_in_process_run(
    ros_master: RosMaster, spawn: Spawn, tmp_path: Path
) -> None:
    import json

    out = tmp_path / "ros_run"
    bag_path = tmp_path / "frontal.bag"
    spawn("loadshare.ros.controller_node", "--scenario", "frontal", log="controller_node")
    recorder = record_bag_process(ros_master, bag_path, bag_topics(), tmp_path / "rosbag.log")
    try:
        sim = spawn(
            "loadshare.ros.sim_node", "--scenario", "frontal", "--out", str(out), log="sim_node"
        )
        assert _wait(sim, 600.0) == 0, (tmp_path / "sim_node.log").read_text()[-2000:]
    finally:
        stop_process(recorder)  # SIGINT: rosbag closes the bag
    ros = json.loads((out / "metrics.json").read_text())
    local = run_scenario("frontal", load_node_config().controller).metrics  # the node's config

    assert ros["transport"] == "ros" and ros["ros_missed_ticks"] == 0
    assert ros["ros_unacknowledged"] == 0
    assert not ros["collided"] and ros["contacts"] == 0
    assert ros["min_clearance_m"] > 0.0
    assert abs(ros["min_clearance_m"] - local["min_clearance_m"]) <= 0.03
    assert ros["duration_s"] == pytest.approx(local["duration_s"])
    assert ros["success"] == local["success"]
    # Stopped short of the box: the base's front edge never reached the box's near face.
    (box,) = load_scenario("frontal").obstacles
    (box_x, box_y), (half_x, half_y, _) = box.center_m, box.half_extents_m
    poses = np.load(out / "recording.npz")["base_pose_odom"]
    assert poses[:, 0].max() + 0.48 < box_x - half_x
    # And where it ended, and how fast it still moved, is what the in-process run says.
    np.testing.assert_allclose(
        ros["final_base_pose_odom"][:2], local["final_base_pose_odom"][:2], atol=0.03
    )
    assert abs(ros["final_base_speed_mps"] - local["final_base_speed_mps"]) <= 0.03

    # The run was recorded with `rosbag record`: the drivers' topics, commands, costmap and /clock.
    topics = load_node_config().ros.topics
    with rosbag.Bag(str(bag_path)) as bag:
        info = bag.get_type_and_topic_info().topics
        n_ticks = round(ros["duration_s"] / 0.01)
        assert info["/clock"].message_count >= 0.95 * n_ticks
        assert info[topics.cmd_vel].message_count >= 0.95 * n_ticks
        assert info[topics.scan].msg_type == "sensor_msgs/LaserScan"
        assert info[topics.wrench].message_count >= 0.95 * n_ticks
        grids = [m for _, m, _ in bag.read_messages(topics=["/loadshare_node/costmap"])]
    # The last costmap marks the box's face lethal (the LIDAR also sees the human) and the robot's
    # own cell is not.
    grid = grids[-1]
    data = np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)
    assert data.min() >= 0 and data.max() == 100
    res = grid.info.resolution
    x = grid.info.origin.position.x + (np.arange(grid.info.width) + 0.5) * res
    y = grid.info.origin.position.y + (np.arange(grid.info.height) + 0.5) * res
    on_box = (np.abs(y[:, None] - box_y) <= half_y + res) & (
        np.abs(x[None, :] - box_x) <= half_x + res
    )
    assert np.count_nonzero(data[on_box] == 100) >= 5
    robot_x, robot_y = ros["final_base_pose_odom"][:2]
    assert data[np.argmin(np.abs(y - robot_y)), np.argmin(np.abs(x - robot_x))] < 100


def test_a_recording_exports_to_a_bag_that_rosbag_and_rostopic_read_back(tmp_path: Path) -> None:
    result = run_scenario(load_scenario("free_x").with_duration(1.5))
    rec = result.recording
    path = export_bag(rec, tmp_path / "free_x.bag")  # the one ROS 1 bag exporter (t = 0 at 0 s)
    topics = load_node_config().ros.topics
    n = rec["t_s"].size
    with rosbag.Bag(str(path)) as bag:
        info = bag.get_type_and_topic_info().topics
        assert info[topics.cmd_vel].message_count == n
        assert info[topics.wrench].message_count == n
        assert info[topics.scan].message_count == rec["scan_t_s"].size
        cmds = [(t.to_sec(), m) for _, m, t in bag.read_messages(topics=[topics.cmd_vel])]
        wrenches = [m for _, m, _ in bag.read_messages(topics=[topics.wrench])]
        scans = [m for _, m, _ in bag.read_messages(topics=[topics.scan])]
    for k in (0, n // 2, n - 1):
        t, msg = cmds[k]
        assert t == pytest.approx(rec["t_s"][k], abs=1e-9)
        assert msg.linear.x == rec["base_twist_cmd"][k][0]
        assert msg.angular.z == rec["base_twist_cmd"][k][2]
        w = wrenches[k].wrench
        assert [w.force.x, w.force.y, w.torque.z] == list(rec["wrench_ft"][k][[0, 1, 5]])
    ranges = np.asarray(scans[-1].ranges)
    expected = rec["scan_ranges_m"][-1]
    assert ranges.size == expected.size
    assert np.array_equal(np.isinf(ranges), np.isinf(expected))
    finite = np.isfinite(expected)
    assert np.array_equal(ranges[finite].astype(np.float32), expected[finite])

    rostopic = shutil.which("rostopic")
    assert rostopic is not None
    echo = subprocess.run(
        [rostopic, "echo", "-b", str(path), "-p", topics.cmd_vel],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    rows = [line.split(",") for line in echo.stdout.strip().splitlines()]
    header, body = rows[0], rows[1:]
    assert len(body) == n
    col = header.index("field.linear.x")
    vx = rec["base_twist_cmd"][:, 0]
    assert all(math.isclose(float(r[col]), v) for r, v in zip(body, vx, strict=True))


def _command_lines() -> list[str]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                out.append(
                    (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                )
            except OSError:
                continue
    return out


def test_ros_demo_runs_sim_launch_on_its_own_master_and_stops_everything(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from loadshare.ros.demo import ros_demo

    metrics = ros_demo("free_x", json=True, out_dir=tmp_path / "demo")
    assert capsys.readouterr().out == ""  # json=True: stdout stays free for the caller's JSON
    local = run_scenario("free_x").metrics
    assert metrics["transport"] == "ros" and metrics["ros_missed_ticks"] == 0
    assert metrics["distance_m"] == pytest.approx(local["distance_m"], abs=1e-6)
    assert metrics["ros_latency_ms_p50"] > 0.0
    assert (tmp_path / "demo" / "metrics.json").is_file()
    # Every process it started (master, roslaunch, both nodes) is gone.
    port = metrics["ros_master_uri"].rsplit(":", 1)[1]
    marks = (metrics["ros_run_dir"], str(tmp_path / "demo"), f"-p {port} ")  # nodes, roslaunch, master
    alive = [c for c in _command_lines() if any(m in c for m in marks)]
    assert alive == []
