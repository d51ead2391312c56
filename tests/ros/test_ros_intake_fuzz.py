"""Issue 13: adversarial driver messages through the node's handlers, slots and Controller.step.

The controller node's subscriber callbacks are :mod:`loadshare.ros.intake`; here they get real
ROS messages (geometry_msgs, sensor_msgs, nav_msgs), a seeded share of them corrupted, and each
cycle is gathered and stepped exactly as the node does (``NodeInputs.gather``, ``merge_status``),
without a master. Every cycle: no exception, finite commands within every limit
(:class:`loadshare.fuzz.PromiseChecker`), and a corrupted message gives a fault naming its input.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rospy")

from loadshare.controller import Controller
from loadshare.fuzz import FuzzReport, PromiseChecker
from loadshare.io_types import StatusCode
from loadshare.params import ControllerParams
from loadshare.ros import intake
from loadshare.ros.config import DEFAULT_JOINT_NAMES
from loadshare.ros.convert import converter as convert
from loadshare.ros.node_inputs import NodeInputs
from loadshare.ros.status import merge_status
from loadshare.ros.tare import TareRequests
from loadshare.synthetic import Box2D, SyntheticBench

STEPS = 3000
DT = 0.01
Corruption = Callable[[Any, np.random.Generator, float], StatusCode | None]
_WORSE_THAN_SATURATED = (StatusCode.INVALID_INPUT, StatusCode.STALE_INPUT)


def _wrench_bad(msg: Any, g: np.random.Generator, t: float) -> StatusCode:
    kind = int(g.integers(4))
    if kind == 0:
        value = float(g.choice([np.nan, np.inf, 1e300]))
        setattr(msg.wrench.force, "xyz"[int(g.integers(3))], value)
        return StatusCode.FT_SATURATED if math.isfinite(value) else StatusCode.INVALID_INPUT
    if kind == 1:
        msg.header.frame_id = str(g.choice(["base_link", "", "tool0"]))
    elif kind == 2:
        msg.header.stamp = convert.time_from_s(t + float(g.choice([0.5, 5.0])))
    else:
        msg.wrench.torque.z = -1e300
        return StatusCode.FT_SATURATED
    return StatusCode.INVALID_INPUT


def _scan_bad(msg: Any, g: np.random.Generator, t: float) -> None:
    kind = int(g.integers(6))
    if kind == 0:
        msg.ranges = msg.ranges[: int(g.integers(0, len(msg.ranges)))]
    elif kind == 1:
        msg.header.frame_id = "rear_laser"
    elif kind == 2:
        msg.angle_increment = float(g.choice([0.0, np.nan, 1e39]))
    elif kind == 3:
        msg.angle_min, msg.angle_max = 1e39, 1e39 + 1.0
    elif kind == 4:
        msg.range_min, msg.range_max = 5.0, 1.0
    else:
        msg.header.stamp = convert.time_from_s(t + 3.0)


def _odometry_bad(msg: Any, g: np.random.Generator, t: float) -> None:
    kind = int(g.integers(5))
    o = msg.pose.pose.orientation
    if kind == 0:
        o.x = o.y = o.z = o.w = 0.0
    elif kind == 1:
        o.x, o.y, o.z, o.w = 2.0, 0.0, 0.0, 0.0
    elif kind == 2:
        msg.pose.pose.position.x = float(g.choice([np.nan, 3e17, 1e300]))
    elif kind == 3:
        msg.header.frame_id = "map"
    else:
        msg.child_frame_id = "laser"


def _joints_bad(msg: Any, g: np.random.Generator, t: float) -> None:
    kind = int(g.integers(5))
    if kind == 0:
        msg.name, msg.position, msg.velocity = msg.name[:5], msg.position[:5], msg.velocity[:5]
    elif kind == 1:
        msg.velocity = msg.velocity[:3]
    elif kind == 2:
        pos = list(msg.position)
        pos[int(g.integers(6))] = float(g.choice([np.nan, 100.0, 1e300, -7.0]))
        msg.position = pos
    elif kind == 3:
        msg.header.stamp = convert.time_from_s(t + 2.0)
    else:
        vel = list(msg.velocity)
        vel[0] = math.inf
        msg.velocity = vel


CORRUPT: dict[str, Corruption] = {
    "wrench": _wrench_bad,
    "scan": _scan_bad,
    "odometry": _odometry_bad,
    "joints": _joints_bad,
}


def test_corrupted_driver_messages_through_the_node_handlers_keep_every_promise() -> None:
    g = np.random.default_rng(13)
    params = ControllerParams()
    controller = Controller(params)
    report = FuzzReport(steps=STEPS, seed=13)
    checker = PromiseChecker(controller, report)
    model = controller.robot_model
    bench = SyntheticBench(
        model=model, payload=params.wrench, scan_beams=271, boxes=[Box2D((2.5, 0.3), (0.4, 0.4))]
    )
    bench.q_arm = model.nominal_arm_configuration()
    bench.t_s = 1.0
    slots = NodeInputs(params.watchdog.future_tolerance_s)
    tare = TareRequests(0.25)
    controller.tare()
    named = missed = 0
    try:
        for k in range(STEPS):
            if k % 200 == 0:
                bench.wrench_human_grasp = np.concatenate([g.normal(0.0, 20.0, 3), np.zeros(3)])
            t = bench.t_s
            inputs = bench.inputs(with_scan=k % 4 == 0)
            msgs: dict[str, Any] = {
                "wrench": convert.wrench_input_to_msg(inputs.wrench, "ft_sensor"),
                "odometry": convert.odometry_input_to_msg(inputs.odometry, "odom", "base_link"),
                "joints": convert.joints_input_to_msg(inputs.joints, DEFAULT_JOINT_NAMES),
            }
            if inputs.scan is not None:
                msgs["scan"] = convert.scan_input_to_msg(inputs.scan, "laser")
            corrupted, code = None, None
            if k > 50 and g.random() < 0.3:
                corrupted = str(g.choice(sorted(msgs)))
                code = CORRUPT[corrupted](msgs[corrupted], g, t) or StatusCode.INVALID_INPUT
            intake.take_wrench(slots.wrench, tare, msgs["wrench"])
            intake.take_odometry(slots.odometry, msgs["odometry"], "odom", "base_link")
            intake.take_joints(slots.joints, msgs["joints"], DEFAULT_JOINT_NAMES)
            if "scan" in msgs:
                intake.take_scan(slots.scan, msgs["scan"], "laser")
            gathered, node_faults, _ = slots.gather(t)
            cmd = controller.step(gathered, DT)
            status = merge_status(cmd.status, node_faults)
            if corrupted is not None:
                # named, or hidden behind a worse fault (a scan error lasts until the next scan)
                hidden = code == StatusCode.FT_SATURATED and status.code in _WORSE_THAN_SATURATED
                if status.is_fault and (corrupted in status.inputs or hidden):
                    named += 1
                else:
                    missed += 1
                    report.note(f"step {k}: corrupted {corrupted}, status {status}")
            checker.check(k, cmd, DT, bench.q_arm.copy(), "joints" not in status.inputs)
            if status.is_fault:  # the node publishes zero, and the limiter goes on from it
                controller.limiter.reset(np.zeros(3), np.zeros(6))
                checker.prev_twist, checker.prev_qdot = np.zeros(3), np.zeros(6)
                bench.apply(np.zeros(3), np.zeros(6), DT)
            else:
                bench.apply(cmd.twist_base, cmd.joint_velocities_radps, DT)
    finally:
        controller.close()
    d = report.to_dict()
    assert d["non_finite"] == 0 and d["limit_violations"] == 0, d["examples"]
    assert d["target_violations"] == 0, d["examples"]
    assert missed == 0, report.examples
    assert named > 0.2 * STEPS
