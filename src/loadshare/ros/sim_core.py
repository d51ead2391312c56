"""The simulator bridge's run loop, independent of the ROS version (no rospy, no rclpy).

:class:`SimBridgeCore` runs one scenario with :class:`~loadshare.sim.simulator.Simulator` and plays
its drivers to a controller node through a :class:`LockstepPort`: each control period it publishes
the sensor messages the simulator delivered, ticks ``/clock``, waits for the controller's replies
(:class:`TickReply`) and advances the physics by one period with them. The order per period mirrors
:func:`loadshare.sim.runner.run_scenario`, so a run over ROS equals the in-process run.

The ROS 2 bridge (:mod:`loadshare.ros2.sim_node`) is this loop plus an rclpy port; the ROS 1 bridge
(:mod:`loadshare.ros.sim_node`) has the same loop inline (it can move onto this core by making its
:class:`~loadshare.ros.lockstep.LockstepDriver` the port).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from loadshare.io_types import (
    FloatArray,
    JointStateInput,
    OdometryInput,
    ScanInput,
    WrenchInput,
)
from loadshare.kinematics import RobotModel
from loadshare.params import ControllerParams
from loadshare.ros.config import NodeConfig, sends_positions
from loadshare.ros.lockstep_core import TickReply as TickReply  # re-exported
from loadshare.ros.node_inputs import INPUT_NAMES  # the columns of ros_input_age_s
from loadshare.sim.metrics import compute_metrics
from loadshare.sim.model import check_control_period
from loadshare.sim.runner import Recording, Result
from loadshare.sim.scenario import Scenario
from loadshare.sim.simulator import Simulator

RECORDED: dict[str, tuple[int, ...]] = {
    "t_s": (),
    "base_pose_odom": (3,),
    "base_twist_base": (3,),
    "base_twist_cmd": (3,),
    "joint_positions_rad": (6,),
    "joint_targets_rad": (6,),
    "joint_velocity_cmd_radps": (6,),
    "wrench_ft": (6,),
    "human_force_odom": (3,),
    "board_end_velocity_odom": (3,),
    "clearance_m": (),
    "clearance_base_m": (),
    "clearance_board_m": (),
    "control_step_us": (),
    "ros_latency_ms": (),
    "ros_input_age_s": (4,),
}


class LockstepPort(Protocol):
    """The robot's side of a lock-step run, as a ROS transport provides it."""

    n_unacknowledged: int
    n_late_acknowledged: int
    n_resent: int

    def publish_wrench(self, wrench: WrenchInput) -> None: ...
    def publish_scan(self, scan: ScanInput) -> None: ...
    def publish_odometry(self, odom: OdometryInput) -> None: ...
    def publish_joints(self, joints: JointStateInput) -> None: ...
    def tick(self, t_s: float, timeout_s: float = 5.0) -> TickReply | None: ...


class SimBridgeCore:
    """One scenario, simulated and played over a ROS transport to a controller node.

    Args:
        scenario: the scenario to run.
        config: the node configuration (its controller parameters: rate, robot, limits).
        seed: sensor noise seed.
        realtime_factor: 0 = as fast as the controller answers; otherwise pace to this × wall time.
        tick_timeout_s: wall time to wait for the replies of one tick [s].
        transport: the name recorded in the metrics (``ros``, ``ros2``).
    """

    def __init__(
        self,
        scenario: Scenario,
        config: NodeConfig,
        *,
        seed: int = 0,
        realtime_factor: float = 0.0,
        tick_timeout_s: float = 5.0,
        transport: str = "ros",
    ) -> None:
        self.scenario = scenario
        self.config = config
        self.params: ControllerParams = scenario.controller_params(config.controller)
        self.dt_s = self.params.dt_s
        check_control_period(self.dt_s, scenario.physics_dt_s)
        self.seed = seed
        self.realtime_factor = float(realtime_factor)
        self.tick_timeout_s = float(tick_timeout_s)
        self.transport = transport
        rm = RobotModel(self.params.robot)
        q0 = (
            np.asarray(scenario.arm_configuration_rad)
            if scenario.arm_configuration_rad is not None
            else rm.nominal_arm_configuration(
                rm.equilibrium_grasp_pose_base(self.params.admittance)
            )
        )
        self.sim = Simulator(
            scenario,
            self.params.robot,
            self.params.limits,
            arm_configuration_rad=q0,
            control_dt_s=self.dt_s,
            rng=np.random.default_rng(seed),
        )
        self._published: dict[str, float] = {}
        self.missed_ticks = 0

    def publish_new_sensor_messages(self, port: LockstepPort) -> JointStateInput:
        """Publish what the simulated drivers delivered since the last period; return the joints."""
        inputs = self.sim.inputs()
        if inputs.joints.stamp_s != self._published.get("joints"):
            port.publish_joints(inputs.joints)
        if inputs.odometry.stamp_s != self._published.get("odometry"):
            port.publish_odometry(inputs.odometry)
        if inputs.scan is not None:
            port.publish_scan(inputs.scan)
        if inputs.wrench.stamp_s != self._published.get("wrench"):
            port.publish_wrench(
                inputs.wrench
            )  # last: the FT reading is what the controller reacts to
        self._published.update(
            joints=inputs.joints.stamp_s,
            odometry=inputs.odometry.stamp_s,
            wrench=inputs.wrench.stamp_s,
        )
        return inputs.joints

    def commands_from(
        self, reply: TickReply, joints: JointStateInput
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Base twist, joint targets and joint rates for the simulator from the controller's reply.

        A trajectory point gives the targets directly; a velocity command is integrated over one
        period from the joint state the controller read, as a velocity controller would.
        """
        qd = (
            reply.joint_velocities_radps
            if reply.joint_velocities_radps is not None
            else np.zeros(6)
        )
        if sends_positions(self.config.ros.arm_command) and reply.joint_positions_rad is not None:
            q_target = reply.joint_positions_rad
        else:
            q_target = np.asarray(joints.positions_rad) + self.dt_s * qd
        return reply.twist_base, q_target, qd

    def run(
        self,
        port: LockstepPort,
        *,
        is_shutdown: Callable[[], bool] = lambda: False,
        log: Callable[[str], None] = lambda _m: None,
        warn: Callable[[str], None] | None = None,
        progress_every_s: float = 1.0,
    ) -> Result:
        """Run the scenario to its end (or until ``is_shutdown()``); progress to ``log``, a missed
        tick to ``warn`` (default ``log``)."""
        warn = log if warn is None else warn
        sc, sim = self.scenario, self.sim
        n_ticks = max(1, round(sc.duration_s / self.dt_s))
        rec = {k: np.zeros((n_ticks, *s)) for k, s in RECORDED.items()}
        rec["contact_count"] = np.zeros(n_ticks, dtype=np.int64)
        rec["contact_onsets"] = np.zeros(n_ticks, dtype=np.int64)
        status: list[str] = []
        twist, q_target, qd = np.zeros(3), sim.arm_state()[0], np.zeros(6)
        wall0 = time.perf_counter()
        n = 0
        for k in range(n_ticks):
            if is_shutdown():
                break
            joints = self.publish_new_sensor_messages(port)
            t = sim.t_s
            if self.realtime_factor > 0:
                time.sleep(max(0.0, wall0 + t / self.realtime_factor - time.perf_counter()))
            w0 = time.perf_counter()
            reply = port.tick(t, self.tick_timeout_s)
            step_us = (time.perf_counter() - w0) * 1e6
            if reply is None:
                self.missed_ticks += 1
                warn(f"no reply to tick {t:.3f} s: keeping the last commands")
                status.append("no_reply")
                rec["ros_latency_ms"][k] = np.nan
                rec["ros_input_age_s"][k] = np.nan
            else:
                twist, q_target, qd = self.commands_from(reply, joints)
                status.append(reply.status.get("code", ""))
                rec["ros_latency_ms"][k] = 1e3 * reply.latency_s
                rec["ros_input_age_s"][k] = [
                    float(reply.status.get(f"age_{name}_s", "nan")) for name in INPUT_NAMES
                ]
            sim.set_commands(twist, q_target, qd)
            self._record(rec, k, t, twist, q_target, qd, step_us)
            report = sim.step()
            rec["contact_count"][k] = report.max_count
            rec["contact_onsets"][k] = report.onsets
            n = k + 1
            if progress_every_s > 0 and n % max(1, round(progress_every_s / self.dt_s)) == 0:
                log(f"{sc.name} {n * self.dt_s:.1f} / {n_ticks * self.dt_s:.1f} s")
        interrupted = n < n_ticks
        wall = time.perf_counter() - wall0
        arrays: dict[str, Any] = {key: v[:n] for key, v in rec.items()}
        arrays["status"] = np.array(status[:n], dtype=str)
        latency = arrays["ros_latency_ms"][np.isfinite(arrays["ros_latency_ms"])]
        p = self.transport
        extra = {
            "seed": self.seed,
            "obstacle_enabled": self.params.obstacle.enabled,
            "interrupted": interrupted,
            "transport": p,
            f"{p}_latency_ms_p50": float(np.percentile(latency, 50)) if latency.size else None,
            f"{p}_latency_ms_p99": float(np.percentile(latency, 99)) if latency.size else None,
            f"{p}_missed_ticks": self.missed_ticks,
            f"{p}_unacknowledged": port.n_unacknowledged,
            f"{p}_late_acknowledged": port.n_late_acknowledged,
            f"{p}_resent": port.n_resent,
        }
        metrics = compute_metrics(
            arrays, sc, controller=self.params.obstacle.model, wall_time_s=wall, extra=extra
        )
        meta = {
            "scenario": sc.name,
            "source": sc.source,
            "seed": self.seed,
            "duration_s": sc.duration_s,
            "control_dt_s": self.dt_s,
            "transport": p,
            "interrupted": interrupted,
        }
        return Result(
            scenario=sc,
            params=self.params,
            seed=self.seed,
            metrics=metrics,
            recording=Recording(arrays, meta),
            interrupted=interrupted,
            timings={"total": wall},
        )

    def _record(
        self,
        rec: dict[str, np.ndarray],
        k: int,
        t: float,
        twist: FloatArray,
        q_target: FloatArray,
        qd: FloatArray,
        step_us: float,
    ) -> None:
        sim = self.sim
        cb, cbo = sim.clearances_m()
        rec["t_s"][k] = t
        rec["base_pose_odom"][k] = sim.base_pose_odom()
        rec["base_twist_base"][k] = sim.base_twist_base()
        rec["base_twist_cmd"][k] = twist
        rec["joint_positions_rad"][k] = sim.arm_state()[0]
        rec["joint_targets_rad"][k] = q_target
        rec["joint_velocity_cmd_radps"][k] = qd
        latest = sim.wrench_channel.latest
        rec["wrench_ft"][k] = latest.wrench_ft if latest is not None else np.nan
        rec["human_force_odom"][k] = sim.hand.effort_force_odom
        rec["board_end_velocity_odom"][k] = sim.body_velocity_odom("board_end")[:3]
        rec["clearance_base_m"][k] = cb
        rec["clearance_board_m"][k] = cbo
        rec["clearance_m"][k] = min(cb, cbo)
        rec["control_step_us"][k] = step_us
