"""control_msgs/FollowJointTrajectory on ROS 2: the generated interface and the node's action client.

control_msgs has no wheel; ``scripts/build_ros2_interfaces.sh`` generates FollowJointTrajectory (and
JointTolerance, JointComponentTolerance) with Jazzy's field lists. The controller node runs as its own
process with ``ros.arm_command: action``; this test process is the UR driver's
``scaled_joint_trajectory_controller/follow_joint_trajectory`` action server
(:class:`loadshare.ros2.lockstep.LockstepDriver`, a real rclpy ActionServer), in lock-step on /clock.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.impl.implementation_singleton import rclpy_implementation
from std_srvs.srv import Trigger

from loadshare.controller import Controller
from loadshare.io_types import ControllerInputs, ScanInput, StatusCode
from loadshare.ros.config import load_node_config
from loadshare.ros2.lockstep import LockstepDriver
from loadshare.synthetic import Box2D, SyntheticBench

control_msgs_action = pytest.importorskip("control_msgs.action")
RCLError = rclpy_implementation.RCLError  # what rcl's failures raise in rclpy
FollowJointTrajectory = control_msgs_action.FollowJointTrajectory

NODE = "/loadshare_node"
# The node process is up once it is matched; in a fresh environment it first compiles the
# controller's kernels (minutes on a loaded machine), so the wait is long and ends on the match.
CONNECT_TIMEOUT_S = 600.0

# Jazzy's control_msgs (5.0.0 to 5.8.0): FollowJointTrajectory's fields in order, and the type hashes
# that rosidl_generator_type_description computes from the upstream interface files of 5.8.0 (run
# once by hand; all 28 hashes of the action's types agreed). Endpoints of an action compare them.
GOAL_FIELDS = {
    "trajectory": "trajectory_msgs/JointTrajectory",
    "multi_dof_trajectory": "trajectory_msgs/MultiDOFJointTrajectory",
    "path_tolerance": "sequence<control_msgs/JointTolerance>",
    "component_path_tolerance": "sequence<control_msgs/JointComponentTolerance>",
    "goal_tolerance": "sequence<control_msgs/JointTolerance>",
    "component_goal_tolerance": "sequence<control_msgs/JointComponentTolerance>",
    "goal_time_tolerance": "builtin_interfaces/Duration",
}
RESULT_FIELDS = {"error_code": "int32", "error_string": "string"}
FEEDBACK_FIELDS = {
    "header": "std_msgs/Header",
    "joint_names": "sequence<string>",
    "desired": "trajectory_msgs/JointTrajectoryPoint",
    "actual": "trajectory_msgs/JointTrajectoryPoint",
    "error": "trajectory_msgs/JointTrajectoryPoint",
    "multi_dof_joint_names": "sequence<string>",
    "multi_dof_desired": "trajectory_msgs/MultiDOFJointTrajectoryPoint",
    "multi_dof_actual": "trajectory_msgs/MultiDOFJointTrajectoryPoint",
    "multi_dof_error": "trajectory_msgs/MultiDOFJointTrajectoryPoint",
}
UPSTREAM_TYPE_HASHES = {
    "control_msgs/action/FollowJointTrajectory": "RIHS01_"
    "738ebcb7a2d7cfa42f9f1001cc99ce3a4383d1cfe508015d9be8485e4b1c66f6",
    "control_msgs/action/FollowJointTrajectory_Goal": "RIHS01_"
    "8a9060704b269608f5a340934cc26e66869dd14bdac29e2e7fd9ec8b9882d205",
    "control_msgs/action/FollowJointTrajectory_Result": "RIHS01_"
    "8002e99ed2c14c6faa522f2a93c26d744c5982f254f9e98ff9c6f19789bdb220",
    "control_msgs/action/FollowJointTrajectory_Feedback": "RIHS01_"
    "3fd0aaecf71725121ae1ff7f01098a5e0da581e672be18a6b2c286cb43d96b49",
    "control_msgs/action/FollowJointTrajectory_SendGoal": "RIHS01_"
    "b13789dddc325a7a962825c45e28c77d37237ec129dd0c34dc5994562938c57f",
    "control_msgs/msg/JointTolerance": "RIHS01_"
    "c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648",
    "control_msgs/msg/JointComponentTolerance": "RIHS01_"
    "739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4",
}


def _share_json(rel: str) -> dict[str, object]:
    import control_msgs

    share = Path(control_msgs.__file__).resolve().parents[4] / "share" / "control_msgs"
    return json.loads((share / rel).read_text())


def test_follow_joint_trajectory_has_jazzys_fields_and_type_hashes() -> None:
    assert FollowJointTrajectory.Goal.get_fields_and_field_types() == GOAL_FIELDS
    assert FollowJointTrajectory.Result.get_fields_and_field_types() == RESULT_FIELDS
    assert FollowJointTrajectory.Feedback.get_fields_and_field_types() == FEEDBACK_FIELDS
    assert FollowJointTrajectory.Result.GOAL_TOLERANCE_VIOLATED == -5
    hashes = {
        h["type_name"]: h["hash_string"]
        for h in _share_json("action/FollowJointTrajectory.json")["type_hashes"]  # type: ignore[attr-defined]
    }
    for name, expected in UPSTREAM_TYPE_HASHES.items():
        assert hashes[name] == expected, name


def _float32_scan(scan: ScanInput) -> ScanInput:
    """The scan as it arrives over the wire (LaserScan ranges are float32)."""
    ranges = np.asarray(scan.ranges_m, dtype=np.float32).astype(np.float64)
    return dataclasses.replace(scan, ranges_m=ranges)


def _bench(controller: Controller) -> SyntheticBench:
    bench = SyntheticBench(
        model=controller.robot_model,
        boxes=[Box2D((2.5, 0.3), (0.3, 0.3))],
        payload=controller.params.wrench,
    )
    bench.q_arm = controller.robot_model.nominal_arm_configuration()
    return bench


def test_the_node_sends_one_goal_per_cycle_with_the_in_process_positions(
    ros2_session: dict[str, str],
    spawn: Callable[..., object],
    node_config_file: Callable[..., Path],
) -> None:
    config_path = node_config_file(arm_command="action", diagnostics_rate_hz=0.0)
    config = load_node_config(config_path)
    spawn(
        "loadshare.ros2.controller_node",
        "--config",
        str(config_path),
        "--ros-args",
        "-p",
        "use_sim_time:=true",
        log="controller_node",
    )
    driver = LockstepDriver(config)  # the action server of the UR driver
    # Created now, so that the node has discovered it (and can answer it) long before the call.
    change_state = driver.node.create_client(ChangeState, f"{NODE}/change_state")
    try:
        driver.wait_for_controller(CONNECT_TIMEOUT_S)
        assert driver.call("reset", Trigger.Request()).success
        # the node's action client, as the graph lists it (discovery arrives piecemeal: wait for it)
        expected = (config.ros.topics.arm_action, ["control_msgs/action/FollowJointTrajectory"])
        deadline = time.monotonic() + 60.0
        clients: list[tuple[str, list[str]]] = []
        while time.monotonic() < deadline:
            try:
                clients = rclpy.action.get_action_client_names_and_types_by_node(
                    driver.node, "loadshare_node", "/"
                )
            except RCLError:
                # the node is in the graph before its endpoints are: rcl then fails the query
                # ("error not set", seen once in CI); it is not discovered yet, so ask again
                clients = []
            if expected in [(n, list(t)) for n, t in clients]:
                break
            time.sleep(0.05)
        assert expected in [(n, list(t)) for n, t in clients], clients
        reference = Controller(config.controller)
        bench = _bench(reference)
        tare_reading = bench.wrench_reading()
        driver.publish_tare(tare_reading, 0.0)
        bench.wrench_human_grasp = np.array([30.0, 5.0, 0.0, 0.0, 0.0, 2.0])
        dt = config.controller.dt_s
        n_ticks = 40
        for k in range(n_ticks):
            inputs = bench.inputs(with_scan=k % 4 == 0)  # a 25 Hz LIDAR
            scan = None if inputs.scan is None else _float32_scan(inputs.scan)
            driver.publish_joints(inputs.joints)
            driver.publish_odometry(inputs.odometry)
            if scan is not None:
                driver.publish_scan(scan)
            driver.publish_wrench(inputs.wrench)
            n_before = driver.n_goals
            reply = driver.tick(inputs.t_s, timeout_s=30.0)
            assert reply is not None, f"no reply to tick {k}"
            assert driver.n_goals == n_before + 1  # exactly one goal per cycle
            if k == 0:
                reference.tare(tare_reading, inputs.joints.positions_rad)
            ref = reference.step(
                ControllerInputs(inputs.t_s, inputs.wrench, inputs.odometry, inputs.joints, scan),
                dt,
            )
            assert reply.code == ref.status.code == StatusCode.OK, reply.status
            assert reply.joint_positions_rad is not None
            np.testing.assert_allclose(
                reply.joint_positions_rad, ref.joint_positions_target_rad, atol=1e-9
            )
            # the goal's point carries the velocities too (no velocity topic in this mode)
            assert reply.joint_velocities_radps is not None
            np.testing.assert_allclose(
                reply.joint_velocities_radps, ref.joint_velocities_radps, atol=1e-9
            )
            np.testing.assert_allclose(reply.twist_base, ref.twist_base, atol=1e-9)
            bench.apply(reply.twist_base, reply.joint_velocities_radps, dt)
        reference.close()
        goal = driver.last_goal
        assert tuple(goal.trajectory.joint_names) == config.ros.joint_names
        (point,) = goal.trajectory.points
        assert point.time_from_start.nanosec == round(config.ros.trajectory_time_from_start_s * 1e9)
        assert driver.n_unacknowledged == 0 and driver.n_bad_commands == 0
        assert np.linalg.norm(bench.q_arm - reference.robot_model.nominal_arm_configuration()) > 0

        # Deactivate: a controlled stop holds the arm where it was last measured, by one more goal.
        held = inputs.joints.positions_rad
        n_before = driver.n_goals
        req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
        assert change_state.wait_for_service(timeout_sec=30.0)
        future = change_state.call_async(req)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and (not future.done() or driver.n_goals == n_before):
            time.sleep(0.01)
        assert future.done() and future.result().success
        assert driver.n_goals == n_before + 1
        (point,) = driver.last_goal.trajectory.points
        np.testing.assert_allclose(np.asarray(point.positions), held, atol=1e-12)
        np.testing.assert_array_equal(np.asarray(point.velocities), np.zeros(6))
    finally:
        driver.close()
