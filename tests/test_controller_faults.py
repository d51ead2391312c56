"""Issue 13: a bad reading is a fault, a fault is a controlled stop from the executed state.

Regression tests of each reproduced failure: the hold target (never q = 0), impossible joint
positions, the scan's beam count after ``reset()``, and every exception that used to escape
``Controller.step`` on sensor data.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from loadshare.controller import Controller
from loadshare.io_types import ControllerCommands, ControllerInputs, StatusCode
from loadshare.params import ControllerParams
from loadshare.synthetic import SyntheticBench

DT = 0.01


@pytest.fixture(scope="module")
def model():
    return Controller(ControllerParams()).robot_model


def _moving(model, seconds: float = 0.6) -> tuple[Controller, SyntheticBench]:
    """A controller driving the bench forward under a 20 N pull (so a stop has something to do)."""
    c = Controller(ControllerParams(), robot_model=model)
    bench = SyntheticBench(model=model, payload=c.params.wrench)
    bench.q_arm = model.nominal_arm_configuration()
    c.tare()
    _run(c, bench, 0.2)  # tared with nobody pulling
    bench.wrench_human_grasp = np.array([20.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    _run(c, bench, seconds)
    return c, bench


def _run(c: Controller, bench: SyntheticBench, seconds: float) -> list[ControllerCommands]:
    out = []
    for k in range(round(seconds / DT)):
        cmd = c.step(bench.inputs(with_scan=k % 2 == 0), DT)
        bench.apply(cmd.twist_base, cmd.joint_velocities_radps, DT)
        out.append(cmd)
    return out


def _assert_within_limits(c: Controller, cmd: ControllerCommands, prev_twist: np.ndarray) -> None:
    lim = c.params.limits
    assert np.all(np.isfinite(cmd.twist_base)) and np.all(np.isfinite(cmd.joint_velocities_radps))
    assert np.all(np.isfinite(cmd.joint_positions_target_rad))
    assert np.hypot(*cmd.twist_base[:2]) <= lim.base_speed_mps + 1e-9
    assert np.hypot(*(cmd.twist_base[:2] - prev_twist[:2])) <= lim.base_accel_mps2 * DT + 1e-9
    assert abs(cmd.twist_base[2] - prev_twist[2]) <= lim.base_yaw_accel_radps2 * DT + 1e-9
    assert np.all(cmd.joint_positions_target_rad >= np.asarray(lim.joint_lower_rad) - 1e-12)
    assert np.all(cmd.joint_positions_target_rad <= np.asarray(lim.joint_upper_rad) + 1e-12)


def _joint_step_bound(c: Controller) -> np.ndarray:
    """How far a target may be from the arm: the streaming lead plus one period of joint motion."""
    return 0.05 + DT * np.asarray(c.params.limits.joint_speed_radps)


# ------------------------------------------------------------------ 1: the hold target
def test_consecutive_invalid_joint_states_hold_the_arm_where_it_was_measured_last(model) -> None:
    c, bench = _moving(model)
    q_last = bench.q_arm.copy()
    prev = c.limiter.previous_twist.copy()
    for _ in range(20):  # before the fix the second cycle held q = 0, 1.53 rad away
        inputs = bench.inputs(with_scan=True)
        inputs.joints.positions_rad = np.full(6, np.nan)
        cmd = c.step(inputs, DT)
        assert cmd.status.code == StatusCode.INVALID_INPUT and "joints" in cmd.status.inputs
        _assert_within_limits(c, cmd, prev)
        assert np.all(np.abs(cmd.joint_positions_target_rad - q_last) <= _joint_step_bound(c))
        bench.apply(cmd.twist_base, cmd.joint_velocities_radps, DT)
        prev = cmd.twist_base
        # the target follows the executed (decelerating) arm: the bench runs the velocities exactly
        assert np.abs(cmd.joint_positions_target_rad - bench.q_arm).max() <= 0.05 + 1e-9
    # the stop ends with zero joint velocity and the target on the arm
    assert np.all(cmd.joint_velocities_radps == 0.0)
    assert np.abs(cmd.joint_positions_target_rad - bench.q_arm).max() <= 0.05 + 1e-9


def test_a_fault_in_the_very_first_cycle_holds_the_measured_arm(model) -> None:
    c = Controller(ControllerParams(), robot_model=model)
    bench = SyntheticBench(model=model, payload=c.params.wrench)
    bench.q_arm = model.nominal_arm_configuration() + np.array([0.3, -0.2, 0.1, 0.2, -0.3, 0.4])
    inputs = bench.inputs(with_scan=False)  # no scan yet: stale_input scan
    cmd = c.step(inputs, DT)
    assert cmd.status.code == StatusCode.STALE_INPUT
    np.testing.assert_array_equal(cmd.joint_positions_target_rad, bench.q_arm)
    inputs.joints.positions_rad = np.full(6, np.inf)  # and then invalid: still that arm
    cmd = c.step(inputs, DT)
    np.testing.assert_array_equal(cmd.joint_positions_target_rad, bench.q_arm)


# ------------------------------------------------------------------ 2: impossible joints
@pytest.mark.parametrize("value", [7.0, 100.0, 1e300, -6.5])
def test_joint_positions_outside_the_range_plus_margin_are_invalid_input(model, value) -> None:
    c, bench = _moving(model)
    q_last = bench.q_arm.copy()
    prev = c.limiter.previous_twist.copy()
    assert np.hypot(*prev[:2]) > 0.05  # it was moving
    for _ in range(3):
        inputs = bench.inputs(with_scan=True)
        q = inputs.joints.positions_rad.copy()
        q[0] = value
        inputs.joints.positions_rad = q
        cmd = c.step(inputs, DT)
        assert cmd.status.code == StatusCode.INVALID_INPUT
        assert cmd.status.inputs == ("joints",)
        assert "joints.positions_rad[0]" in cmd.status.message
        _assert_within_limits(c, cmd, prev)
        assert np.hypot(*cmd.twist_base[:2]) < np.hypot(*prev[:2])  # decelerating
        assert np.all(np.abs(cmd.joint_positions_target_rad - q_last) <= _joint_step_bound(c))
        prev = cmd.twist_base


def test_a_joint_just_inside_the_margin_is_accepted(model) -> None:
    c, bench = _moving(model)
    margin = c.params.watchdog.joint_range_margin_rad
    inputs = bench.inputs(with_scan=True)
    q = inputs.joints.positions_rad.copy()
    q[5] = c.params.limits.joint_upper_rad[5] + 0.5 * margin
    inputs.joints.positions_rad = q
    cmd = c.step(inputs, DT)
    assert "joints" not in cmd.status.inputs


# ------------------------------------------------------------------ 3: reset forgets the beams
def test_reset_forgets_the_first_scans_beam_count(model) -> None:
    c, bench = _moving(model)
    first = bench.inputs(with_scan=True)
    n = first.scan.ranges_m.size
    other = dataclasses.replace(first.scan, ranges_m=np.concatenate([first.scan.ranges_m, [np.inf]]))
    cmd = c.step(dataclasses.replace(first, scan=other), DT)
    assert cmd.status.code == StatusCode.INVALID_INPUT and cmd.status.inputs == ("scan",)
    assert f"expected {n}" in cmd.status.message
    c.reset()

    def wider(inputs: ControllerInputs) -> ControllerInputs:
        return dataclasses.replace(inputs, scan=dataclasses.replace(
            inputs.scan,
            ranges_m=np.concatenate([inputs.scan.ranges_m, [np.inf]]),
            angle_increment_rad=inputs.scan.angle_increment_rad * (n - 1) / n,
        ))

    for _ in range(2):  # a new LIDAR is welcome after a reset: two scans agree on n + 1 beams
        cmd = c.step(wider(bench.inputs(with_scan=True)), DT)
        assert "scan" not in cmd.status.inputs
    # and from now on n + 1 beams is what is expected
    cmd = c.step(bench.inputs(with_scan=True), DT)
    assert cmd.status.inputs == ("scan",) and f"expected {n + 1}" in cmd.status.message


def test_one_wrong_scan_after_a_reset_does_not_lock_out_the_real_ones(model) -> None:
    """Issue 13 (noticed in session 5): the first scan after a reset set the expected beam count,
    so a plausible scan with another count (a wrong driver setting for one message) had every
    real scan refused until the next reset. Now two scans in a row with one count set it."""
    c, bench = _moving(model)
    n = bench.inputs(with_scan=True).scan.ranges_m.size
    c.reset()
    inputs = bench.inputs(with_scan=True)
    odd = dataclasses.replace(inputs.scan, ranges_m=inputs.scan.ranges_m[::2].copy(),
                              angle_increment_rad=2.0 * inputs.scan.angle_increment_rad)
    cmd = c.step(dataclasses.replace(inputs, scan=odd), DT)
    assert "scan" not in cmd.status.inputs  # valid on its own: nothing to compare it with yet
    for _ in range(5):  # the real LIDAR's scans are taken, not refused
        cmd = c.step(bench.inputs(with_scan=True), DT)
        assert "scan" not in cmd.status.inputs, cmd.status.message
    # and after two of them, n beams is expected: the odd scan is now refused
    inputs = bench.inputs(with_scan=True)
    cmd = c.step(dataclasses.replace(inputs, scan=dataclasses.replace(
        inputs.scan, ranges_m=inputs.scan.ranges_m[::2].copy(),
        angle_increment_rad=2.0 * inputs.scan.angle_increment_rad)), DT)
    assert cmd.status.inputs == ("scan",) and f"expected {n}" in cmd.status.message


# ------------------------------------------------------------------ 6: nothing escapes
def _corrupt(case: str, inputs: ControllerInputs) -> tuple[ControllerInputs, str]:
    scan = inputs.scan
    assert scan is not None
    r = dataclasses.replace
    if case == "odometry_3e17":
        return r(inputs, odometry=r(inputs.odometry, pose_odom=np.array([3e17, 0.0, 0.0]))), "odometry"
    if case == "odometry_1e300_y":
        return r(inputs, odometry=r(inputs.odometry, pose_odom=np.array([0.0, -1e300, 0.0]))), "odometry"
    if case == "angle_min_beyond_float32":
        return r(inputs, scan=r(scan, angle_min_rad=1e39)), "scan"
    if case == "angle_increment_beyond_float32":
        return r(inputs, scan=r(scan, angle_increment_rad=-1e39)), "scan"
    if case == "scan_span_of_three_turns":
        return r(inputs, scan=r(scan, angle_increment_rad=6 * np.pi / scan.ranges_m.size)), "scan"
    if case == "range_max_1e300":
        return r(inputs, scan=r(scan, range_max_m=1e300)), "scan"
    if case == "wrench_stamp_none":
        return r(inputs, wrench=r(inputs.wrench, stamp_s=None)), "wrench"
    if case == "odometry_stamp_str":
        return r(inputs, odometry=r(inputs.odometry, stamp_s="now")), "odometry"
    if case == "joints_stamp_none":
        return r(inputs, joints=r(inputs.joints, stamp_s=None)), "joints"
    if case == "scan_stamp_str":
        return r(inputs, scan=r(scan, stamp_s="1.0")), "scan"
    if case == "ranges_strings":
        return r(inputs, scan=r(scan, ranges_m=np.array(["1.0"] * scan.ranges_m.size))), "scan"
    if case == "ranges_objects":
        return r(inputs, scan=r(scan, ranges_m=[None] * scan.ranges_m.size)), "scan"
    if case == "ranges_complex":
        return r(inputs, scan=r(scan, ranges_m=scan.ranges_m + 1j)), "scan"
    if case == "wrench_complex":
        return r(inputs, wrench=r(inputs.wrench, wrench_ft=inputs.wrench.wrench_ft + 0.5j)), "wrench"
    if case == "stamp_huge_int":
        return r(inputs, wrench=r(inputs.wrench, stamp_s=10**400)), "wrench"
    if case == "clock_huge_int":
        return r(inputs, t_s=10**400), "clock"
    if case == "joints_huge_ints":
        return r(inputs, joints=r(inputs.joints, positions_rad=[10**400] * 6)), "joints"
    raise AssertionError(case)


CASES = [
    "odometry_3e17",
    "odometry_1e300_y",
    "angle_min_beyond_float32",
    "angle_increment_beyond_float32",
    "scan_span_of_three_turns",
    "range_max_1e300",
    "wrench_stamp_none",
    "odometry_stamp_str",
    "joints_stamp_none",
    "scan_stamp_str",
    "ranges_strings",
    "ranges_objects",
    "ranges_complex",
    "wrench_complex",
    "stamp_huge_int",
    "clock_huge_int",
    "joints_huge_ints",
]


@pytest.mark.parametrize("case", CASES)
def test_bad_sensor_data_is_a_named_fault_and_the_next_good_cycle_is_ok(model, case) -> None:
    c, bench = _moving(model)
    prev = c.limiter.previous_twist.copy()
    bad, name = _corrupt(case, bench.inputs(with_scan=True))
    cmd = c.step(bad, DT)
    assert cmd.status.is_fault and cmd.status.inputs == (name,), str(cmd.status)
    assert "\n" not in cmd.status.message
    _assert_within_limits(c, cmd, prev)
    bench.apply(cmd.twist_base, cmd.joint_velocities_radps, DT)
    cmds = _run(c, bench, 0.1)
    assert all(cm.status.code == StatusCode.OK for cm in cmds[1:]), [str(cm.status) for cm in cmds]


def test_a_huge_integer_period_is_replaced_by_the_nominal_one(model) -> None:
    c, bench = _moving(model)
    prev = c.limiter.previous_twist.copy()
    cmd = c.step(bench.inputs(with_scan=True), 10**400)
    assert cmd.status.code == StatusCode.OK
    _assert_within_limits(c, cmd, prev)  # within one *nominal* period's acceleration


def test_a_deferred_tare_on_a_saturated_reading_stops_and_waits_for_a_good_one(model) -> None:
    c, bench = _moving(model)
    c.tare()  # with the next reading, which is saturated
    bench.wrench_human_grasp = np.array([0.0, 0.0, 290.0, 0.0, 0.0, 0.0])
    for _ in range(3):  # used to raise InputError in every cycle
        cmd = c.step(bench.inputs(with_scan=True), DT)
        assert cmd.status.code == StatusCode.FT_SATURATED and cmd.status.inputs == ("wrench",)
        assert "tare" in cmd.status.message
    bench.wrench_human_grasp = np.array([7.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    cmd = c.step(bench.inputs(with_scan=True), DT)  # the tare happens on this reading
    assert cmd.status.code == StatusCode.OK
    cmds = _run(c, bench, 0.5)
    # 7 N is the new zero: F_ext decays to it at the low-pass filter's 10 Hz (the old 20 N gone)
    assert all(cm.status.code == StatusCode.OK for cm in cmds)
    np.testing.assert_allclose(cmds[-1].signals.wrench_ext, 0.0, atol=1e-6)


def test_an_exception_inside_the_cycle_becomes_a_controlled_stop(model, monkeypatch) -> None:
    c, bench = _moving(model)
    prev = c.limiter.previous_twist.copy()

    def broken(*args, **kwargs):
        raise FloatingPointError("injected failure of the IK")

    monkeypatch.setattr(c.ik, "solve_checked", broken)  # (what the cycle calls)
    for _ in range(3):
        cmd = c.step(bench.inputs(with_scan=True), DT)
        assert cmd.status.code == StatusCode.INVALID_INPUT
        assert cmd.status.inputs == ("controller",)
        assert "FloatingPointError: injected failure of the IK" in cmd.status.message
        _assert_within_limits(c, cmd, prev)
        assert np.hypot(*cmd.twist_base[:2]) < np.hypot(*prev[:2])
        prev = cmd.twist_base
        bench.apply(cmd.twist_base, cmd.joint_velocities_radps, DT)
    monkeypatch.undo()
    cmds = _run(c, bench, 0.1)
    assert cmds[-1].status.code == StatusCode.OK


def test_a_fault_stop_never_exceeds_the_tool_speed(model) -> None:
    c, bench = _moving(model)
    lim = c.params.limits
    J = model.arm_jacobian_base(bench.q_arm, "grasp")[:3]
    # A previous arm command 1.3 × over the tool speed at this configuration, with a large
    # null-space part (fast joints that cancel at the tool): uniform braking at the joint
    # accelerations alone would take several periods to get under the tool limit.
    along = np.linalg.pinv(J) @ np.array([1.3 * lim.tool_speed_mps, 0.0, 0.0])
    null = np.eye(6) - np.linalg.pinv(J) @ J
    rng = np.random.default_rng(5)
    z = null @ rng.normal(size=6)
    qdot = along + z * (0.9 * np.min(np.asarray(lim.joint_speed_radps) - np.abs(along)) / np.abs(z).max())
    assert np.all(np.abs(qdot) < lim.joint_speed_radps)
    assert np.linalg.norm(J @ qdot) == pytest.approx(1.3 * lim.tool_speed_mps)
    c.limiter.reset(c.limiter.previous_twist, qdot)
    inputs = bench.inputs(with_scan=True)
    inputs.wrench.wrench_ft = np.full(6, np.nan)
    cmd = c.step(inputs, DT)
    assert cmd.status.code == StatusCode.INVALID_INPUT
    assert np.linalg.norm(J @ cmd.joint_velocities_radps) <= lim.tool_speed_mps + 1e-9
    # the direction is kept (one factor for the whole arm)
    k = cmd.joint_velocities_radps @ qdot / (qdot @ qdot)
    np.testing.assert_allclose(cmd.joint_velocities_radps, k * qdot, atol=1e-12)
