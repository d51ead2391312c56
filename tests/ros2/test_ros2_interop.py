"""The ROS 2 controller node against a driver side in another process: values, QoS, stale input.

The controller node runs as its own process (``python -m loadshare.ros2.controller_node``, real
rclpy and Fast DDS); this test process plays the drivers (FT 300 wrench, LaserScan, Odometry,
JointState) with :class:`loadshare.ros2.lockstep.LockstepDriver`, in lock-step on ``/clock``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from loadshare.controller import Controller
from loadshare.io_types import ControllerInputs, ScanInput, StatusCode
from loadshare.ros.config import load_node_config
from loadshare.ros2.lockstep import LockstepDriver
from loadshare.synthetic import Box2D, SyntheticBench

NODE = "/loadshare_node"
# The node process is up once it is matched; in a fresh environment it first compiles the
# controller's kernels (minutes on a loaded machine), so the wait is long and ends on the match.
CONNECT_TIMEOUT_S = 600.0


def _start_node(spawn: Callable[..., object], config: Path) -> None:
    spawn(
        "loadshare.ros2.controller_node",
        "--config",
        str(config),
        "--ros-args",
        "-p",
        "use_sim_time:=true",
        log="controller_node",
    )


def _float32_scan(scan: ScanInput) -> ScanInput:
    """The scan as it arrives over the wire (LaserScan ranges are float32)."""
    ranges = np.asarray(scan.ranges_m, dtype=np.float32).astype(np.float64)
    return ScanInput(
        ranges,
        scan.angle_min_rad,
        scan.angle_increment_rad,
        scan.range_min_m,
        scan.range_max_m,
        scan.stamp_s,
        scan.frame,
    )


def _bench(controller: Controller) -> SyntheticBench:
    bench = SyntheticBench(
        model=controller.robot_model,
        boxes=[Box2D((2.5, 0.3), (0.3, 0.3))],
        payload=controller.params.wrench,
    )
    bench.q_arm = controller.robot_model.nominal_arm_configuration()
    return bench


def _call(
    node: rclpy.node.Node,
    srv_type: type,
    name: str,
    request: object,
    *,
    spin: bool = False,
    client: Any = None,
) -> object:
    """Call a service; ``spin``: this node has no executor of its own (spin it here).

    ``client``: one made well before (best: the server has long discovered its response reader,
    which cannot be observed from here); otherwise a new one, given a second for that.
    """
    own = client is None
    if own:
        client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=30.0), name
    if own:
        time.sleep(1.0)
    future = client.call_async(request)
    if spin:
        rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
    deadline = time.monotonic() + 30.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    if own:
        node.destroy_client(client)
    assert future.done(), f"{name} did not answer"
    return future.result()


def test_driver_side_gets_the_in_process_commands_over_ros2_with_matching_qos(
    ros2_session: dict[str, str],
    spawn: Callable[..., object],
    node_config_file: Callable[..., Path],
) -> None:
    config_path = node_config_file(arm_command="both", diagnostics_rate_hz=0.0)
    config = load_node_config(config_path)
    _start_node(spawn, config_path)
    driver = LockstepDriver(config)
    # A reliable command listener (ros2_control's controllers subscribe reliable) must match too.
    got_reliable: list[Twist] = []
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    driver.node.create_subscription(Twist, config.ros.topics.cmd_vel, got_reliable.append, reliable)
    try:
        driver.wait_for_controller(CONNECT_TIMEOUT_S)
        assert driver.call("reset", Trigger.Request()).success
        # QoS as the drivers expect: sensors best effort (sensor data), commands reliable.
        t = config.ros.topics
        for topic in (t.wrench, t.scan, t.odometry, t.joint_states):
            (sub,) = driver.node.get_subscriptions_info_by_topic(topic)
            assert sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        for topic in (t.cmd_vel, t.arm_velocity, t.arm_trajectory):
            # DDS discovers an endpoint before its node's name (which comes with the participant's
            # ros_discovery_info): "_NODE_NAME_UNKNOWN_" until then (a loaded run saw it once).
            deadline = time.monotonic() + CONNECT_TIMEOUT_S
            infos = driver.node.get_publishers_info_by_topic(topic)
            while any(i.node_name == "_NODE_NAME_UNKNOWN_" for i in infos) and time.monotonic() < deadline:
                time.sleep(0.05)
                infos = driver.node.get_publishers_info_by_topic(topic)
            assert [i.node_name for i in infos] == ["loadshare_node"]
            assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE

        reference = Controller(config.controller)
        bench = _bench(reference)
        tare_reading = bench.wrench_reading()  # nobody pulling: payload only
        driver.publish_tare(tare_reading, 0.0)
        bench.wrench_human_grasp = np.array([30.0, 5.0, 0.0, 0.0, 0.0, 2.0])  # a forward pull
        dt = config.controller.dt_s
        vx: list[float] = []
        for k in range(60):
            inputs = bench.inputs()
            scan = _float32_scan(inputs.scan) if inputs.scan is not None else None
            inputs = ControllerInputs(
                inputs.t_s, inputs.wrench, inputs.odometry, inputs.joints, scan
            )
            driver.publish_joints(inputs.joints)
            driver.publish_odometry(inputs.odometry)
            if k % 4 == 0 and scan is not None:  # a 25 Hz LIDAR
                driver.publish_scan(scan)
            driver.publish_wrench(inputs.wrench)
            reply = driver.tick(inputs.t_s, timeout_s=30.0)
            assert reply is not None, f"no reply to tick {k}"
            if k == 0:
                reference.tare(tare_reading, inputs.joints.positions_rad)
            ref_inputs = ControllerInputs(
                inputs.t_s,
                inputs.wrench,
                inputs.odometry,
                inputs.joints,
                scan if k % 4 == 0 else None,
            )
            ref = reference.step(ref_inputs, dt)
            assert reply.code == ref.status.code == StatusCode.OK, reply.status
            np.testing.assert_allclose(reply.twist_base, ref.twist_base, atol=1e-9)
            assert reply.joint_velocities_radps is not None
            assert reply.joint_positions_rad is not None
            np.testing.assert_allclose(
                reply.joint_velocities_radps, ref.joint_velocities_radps, atol=1e-9
            )
            np.testing.assert_allclose(
                reply.joint_positions_rad, ref.joint_positions_target_rad, atol=1e-9
            )
            vx.append(float(reply.twist_base[0]))
            bench.apply(reply.twist_base, reply.joint_velocities_radps, dt)
        reference.close()
        # The forward pull accelerates the base forward (the admittance integrates F/M).
        assert vx[-1] > vx[5] > 0.0
        assert driver.n_unacknowledged == 0 and driver.n_bad_commands == 0
        assert len(got_reliable) >= 55
    finally:
        driver.close()


def test_a_stale_wrench_stops_the_robot_and_reports_on_status_and_diagnostics(
    ros2_session: dict[str, str],
    spawn: Callable[..., object],
    node_config_file: Callable[..., Path],
) -> None:
    config_path = node_config_file(arm_command="both", diagnostics_rate_hz=20.0)
    config = load_node_config(config_path)
    _start_node(spawn, config_path)
    driver = LockstepDriver(config)
    diagnostics: list[DiagnosticArray] = []
    driver.node.create_subscription(
        DiagnosticArray, config.ros.topics.diagnostics, diagnostics.append, 100
    )
    change_state = driver.node.create_client(ChangeState, f"{NODE}/change_state")  # made early
    try:
        driver.wait_for_controller(CONNECT_TIMEOUT_S)
        assert driver.call("reset", Trigger.Request()).success
        reference = Controller(config.controller)
        bench = _bench(reference)
        reference.close()
        driver.publish_tare(bench.wrench_reading(), 0.0)
        bench.wrench_human_grasp = np.array([30.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        dt, timeout = config.controller.dt_s, config.controller.watchdog.wrench_timeout_s
        t_last_wrench = None
        replies = []
        for k in range(50):
            inputs = bench.inputs(with_scan=k % 4 == 0)  # a 25 Hz LIDAR
            driver.publish_joints(inputs.joints)
            driver.publish_odometry(inputs.odometry)
            if inputs.scan is not None:
                driver.publish_scan(inputs.scan)
            if k < 20:  # then the FT sensor goes silent
                driver.publish_wrench(inputs.wrench)
                t_last_wrench = inputs.t_s
            reply = driver.tick(inputs.t_s, timeout_s=30.0)
            assert reply is not None
            replies.append(reply)
            assert reply.joint_velocities_radps is not None
            bench.apply(reply.twist_base, reply.joint_velocities_radps, dt)
        assert t_last_wrench is not None
        moving = [r for r in replies[:20] if r.code == StatusCode.OK]
        assert len(moving) == 20 and np.linalg.norm(moving[-1].twist_base) > 0.0
        stale = [r for r in replies if r.t_s - t_last_wrench > timeout + 1e-9]
        assert stale, "the run never reached the wrench timeout"
        for r in stale:
            # A controlled stop in the cycle the reading went stale: zero base and joint rates,
            # the arm held at its last measured position.
            assert r.code == StatusCode.STALE_INPUT and "wrench" in r.status["inputs"]
            np.testing.assert_array_equal(r.twist_base, np.zeros(3))
            assert r.joint_velocities_radps is not None and r.joint_positions_rad is not None
            np.testing.assert_array_equal(r.joint_velocities_radps, np.zeros(6))
            np.testing.assert_allclose(r.joint_positions_rad, bench.q_arm, atol=1e-12)
        # Before the timeout the last reading is still fresh: no stop yet.
        assert all(
            r.code == StatusCode.OK for r in replies if r.t_s - t_last_wrench < timeout - 1e-9
        )
        deadline = time.monotonic() + 60.0  # ends on the event; long for a loaded machine
        while time.monotonic() < deadline and not any(
            _diag(m).level == DiagnosticStatus.ERROR for m in diagnostics
        ):
            time.sleep(0.02)
        errors = [_diag(m) for m in diagnostics if _diag(m).level == DiagnosticStatus.ERROR]
        assert errors, "no ERROR on /diagnostics"
        values = {kv.key: kv.value for kv in errors[-1].values}
        assert values["code"] == "stale_input" and "wrench" in values["inputs"]
        assert errors[-1].hardware_id == NODE

        # Lifecycle: deactivate is a controlled stop too (zero, arm held, status disabled).
        req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
        name = f"{NODE}/change_state"
        assert _call(driver.node, ChangeState, name, req, client=change_state).success
        deadline = time.monotonic() + 60.0  # ends on the event; long for a loaded machine
        while (
            time.monotonic() < deadline and _diag(diagnostics[-1]).message.find("deactivated") < 0
        ):
            time.sleep(0.02)
        last = _diag(diagnostics[-1])
        assert "deactivated" in last.message and last.level == DiagnosticStatus.WARN
        np.testing.assert_array_equal(driver.twist_base, np.zeros(3))
    finally:
        driver.close()


def test_admittance_gains_are_run_time_parameters_with_ranges(
    ros2_session: dict[str, str],
    spawn: Callable[..., object],
    node_config_file: Callable[..., Path],
) -> None:
    config_path = node_config_file()
    _start_node(spawn, config_path)
    node = rclpy.create_node("loadshare_param_client")
    try:

        def set_param(name: str, value: ParameterValue) -> tuple[bool, str]:
            req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
            (res,) = _call(node, SetParameters, f"{NODE}/set_parameters", req, spin=True).results
            return bool(res.successful), str(res.reason)

        def double(v: float) -> ParameterValue:
            return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)

        ok, reason = set_param("admittance_ramp_s", double(0.5))  # the blend time (ROS 1's too)
        assert ok, reason
        ok, reason = set_param("admittance_ramp_s", double(-1.0))  # outside its range [0, 60]
        assert not ok
        ok, reason = set_param("admittance.damping_base.x", double(30.0))
        assert ok, reason
        ok, reason = set_param("admittance.damping_base.x", double(-1.0))
        assert not ok and "admittance.damping_base.x" in reason
        ok, reason = set_param("rate_hz", double(50.0))
        assert not ok and "read-only" in reason
        # zero damping and zero stiffness on an end-effector axis: rejected by the parameter check
        ok, reason = set_param("admittance.stiffness.x", double(0.0))
        assert ok, reason
        ok, reason = set_param("admittance.damping_ee.x", double(0.0))
        assert not ok and "damping_ee" in reason
    finally:
        node.destroy_node()


def _diag(msg: DiagnosticArray) -> DiagnosticStatus:
    (entry,) = msg.status
    return entry
