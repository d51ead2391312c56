"""The controller node's adapter core, independent of the ROS version (no rospy, no rclpy).

What a controller node does between its subscribers and its publishers, whichever ROS it runs on:
keep the newest input of each stream (:class:`~loadshare.ros.node_inputs.NodeInputs`), apply tare
requests, call :meth:`Controller.step <loadshare.controller.Controller.step>` once per cycle under
a lock (the services share the controller), fold the node's own input faults into the status, stop
(zero base and arm velocities, hold the arm at its last measured position) on any fault or
non-finite command, and assemble the status values, the ``/diagnostics`` and costmap rates.

The ROS 2 node (:mod:`loadshare.ros2.controller_node`) is this core plus message conversion; the
ROS 1 node (:mod:`loadshare.ros.controller_node`) implements the same cycle inline (moving it onto
this core is a mechanical change of its ``cycle``, ``_publish_*`` and service callbacks).
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from loadshare.controller import Controller
from loadshare.errors import InputError
from loadshare.io_types import (
    ControllerCommands,
    ControllerInputs,
    ControllerSignals,
    FloatArray,
    JointStateInput,
    OdometryInput,
    ScanInput,
    Status,
    StatusCode,
    WrenchInput,
)
from loadshare.params import ControllerParams
from loadshare.ros.config import NodeConfig, load_node_config
from loadshare.ros.input_slots import InputSlot
from loadshare.ros.loop_timing import LoopTiming
from loadshare.ros.node_inputs import NodeInputs, Reading
from loadshare.ros.status_core import NodeFault, merge_status
from loadshare.ros.tare import TareRequests

FT_FRAME = "ft_sensor"  # the URDF frame of the F/T readings (laser frames: the subscriptions')
QUAT_NORM_TOLERANCE = 0.1  # [-] |‖q‖ − 1| beyond this: not an orientation (e.g. (0, 0, 0, 0))


#: [s] default blend time of a run-time admittance change (both nodes' ``admittance_ramp_s``)
ADMITTANCE_RAMP_S = 1.0


def frame_error(name: str, frame_id: str, expected: str) -> str | None:
    """Why a message's frame is not the one its input must be in (None when it is)."""
    if frame_id.lstrip("/") == expected:
        return None
    return f"{name}.frame_id = {frame_id!r}: must be {expected!r}"


def odometry_error(
    frame_id: str,
    child_frame_id: str,
    quat_xyzw: tuple[float, float, float, float],
    config: NodeConfig,
) -> str | None:
    """Why an Odometry message is unusable: wrong frames, or an orientation that is no rotation."""
    ros = config.ros
    return odometry_frames_error(
        frame_id, child_frame_id, quat_xyzw, ros.odom_frame, ros.base_frame
    )


def odometry_frames_error(
    frame_id: str,
    child_frame_id: str,
    quat_xyzw: tuple[float, float, float, float],
    odom_frame: str,
    base_frame: str,
) -> str | None:
    """:func:`odometry_error` with the two frames given."""
    wrong = frame_error("odometry", frame_id, odom_frame) or frame_error(
        "odometry child", child_frame_id, base_frame
    )
    x, y, z, w = quat_xyzw
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if wrong is None and not abs(norm - 1.0) <= QUAT_NORM_TOLERANCE:
        wrong = (
            f"odometry.pose.orientation = ({x}, {y}, {z}, {w}): must be a unit quaternion "
            f"(norm {norm:.3g})"
        )
    return wrong


@dataclass(frozen=True)
class CycleCommands:
    """What one cycle commands (already zeroed on a stop).

    Attributes:
        t_s: the cycle's clock [s].
        dt_s: time since the previous cycle [s].
        twist_base: (3,) [m/s, m/s, rad/s] cmd_vel.
        joint_velocities_radps: (6,) [rad/s] arm velocity command.
        joint_positions_target_rad: (6,) [rad] the trajectory point, or None: publish none (a stop
            before any joint measurement).
        stop: True when the cycle stopped the robot (a fault or a non-finite command).
        status: the merged status of the cycle.
        commands: the controller's own output (signals for F_ext, F_obs).
        inputs: what the controller was given.
        readings: each stream's reading of the cycle.
        enabled: whether the controller is enabled.
        wall_start_s: ``time.perf_counter()`` at the start of the cycle.
        cpu_start_s: ``time.thread_time()`` at the start of the cycle (the control thread's CPU
            time: with the wall time it tells a slow cycle from one that waited for the CPU or
            the GIL).
    """

    t_s: float
    dt_s: float
    twist_base: FloatArray
    joint_velocities_radps: FloatArray
    joint_positions_target_rad: FloatArray | None
    stop: bool
    status: Status
    commands: ControllerCommands
    inputs: ControllerInputs
    readings: dict[str, Reading]
    enabled: bool
    wall_start_s: float
    cpu_start_s: float


@dataclass(frozen=True)
class CostmapSnapshot:
    """A copy of the published costmap: (H, W) grid 0–100, origin (x, y) [m], resolution [m]."""

    grid: np.ndarray
    origin_m: FloatArray
    resolution_m: float


@dataclass(frozen=True)
class CycleReport:
    """What one cycle reports after its commands went out.

    Attributes:
        status: the merged status.
        values: the status' key/value pairs beyond code/inputs/faults (timing, ages, counters).
        wrench_ext: (6,) F_ext, stamped ``wrench_stamp_s``.
        wrench_stamp_s: the stamp of the wrench the cycle used (its clock when none) [s].
        wrench_obs: (3,) F_obs (fx, fy, tau_z).
        publish_diagnostics: True when ``/diagnostics`` is due this cycle.
        publish_status: True when ``~status`` is due this cycle (see :meth:`ControllerCore.report`;
            ``values`` is empty when it is not).
        costmap: the costmap when it is due this cycle, else None.
    """

    status: Status
    values: dict[str, object]
    wrench_ext: FloatArray
    wrench_stamp_s: float
    wrench_obs: FloatArray
    publish_diagnostics: bool
    costmap: CostmapSnapshot | None = field(default=None)
    publish_status: bool = True


class ControllerCore:
    """The ROS-agnostic part of the controller node.

    Args:
        config: controller parameters and the ROS section.
        controller: a prebuilt controller (built from ``config.controller`` when omitted).
    """

    def __init__(self, config: NodeConfig, controller: Controller | None = None) -> None:
        self.config = config
        self.controller = controller if controller is not None else node_controller(config)
        self.period_s = config.controller.dt_s
        # the measured dt jitters: discretise the admittance for half to twice the period now,
        # not one matrix exponential per new dt inside the first seconds' cycles
        self.controller.admittance.warm(0.5 * self.period_s, 2.0 * self.period_s)
        self.inputs = NodeInputs(
            config.controller.watchdog.future_tolerance_s,
            rear_scan=bool(config.ros.topics.rear_scan),
        )
        self.tare_requests = TareRequests(config.ros.tare_window_s)
        self.timing = LoopTiming(self.period_s)
        self.lock = threading.Lock()  # the controller is not thread-safe
        self.n_ignored_joint_states = 0
        self._last_t_s: float | None = None
        self._last_costmap_t_s = -math.inf
        self._last_diag_t_s = -math.inf
        # ~status: every status_every-th cycle, and in any cycle whose state differs from the last
        # one published (at most ros.status_rate_hz while nothing changes)
        rate = config.ros.status_rate_hz
        self.status_every = 1 if rate <= 0 else max(1, math.ceil(config.controller.rate_hz / rate - 1e-9))
        self._cycles_since_status = 0
        self._last_status_key: tuple[object, ...] | None = None

    # ------------------------------------------------------------------ inputs (any thread)
    def put_wrench(self, wrench: WrenchInput, frame_id: str = FT_FRAME) -> None:
        """A converted FT reading in ``frame_id`` (another frame than ft_sensor marks it invalid)."""
        wrong = frame_error("wrench", frame_id, FT_FRAME)
        if wrong is not None:
            self.inputs.wrench.put_error(wrench.stamp_s, wrong)
            return
        self.inputs.wrench.put(wrench)
        self.tare_requests.record(wrench.stamp_s, wrench.wrench_ft)

    def put_scan(
        self,
        slot: InputSlot[ScanInput],
        stamp_s: float,
        make: Callable[[], ScanInput],
        frame_id: str | None = None,
        expected_frame: str = "laser",
    ) -> None:
        """A LaserScan: ``make()`` converts it (an :class:`InputError` marks the stream invalid).

        ``frame_id`` (when given) must be ``expected_frame``.
        """
        try:
            wrong = None if frame_id is None else frame_error(slot.name, frame_id, expected_frame)
            if wrong is not None:
                raise InputError(wrong)
            slot.put(make())
        except InputError as exc:
            slot.put_error(stamp_s, str(exc))

    def put_odometry(
        self,
        odom: OdometryInput,
        frame_id: str,
        child_frame_id: str,
        quat_xyzw: tuple[float, float, float, float],
    ) -> None:
        """A converted Odometry with its frames and raw orientation (checked, see odometry_error)."""
        wrong = odometry_error(frame_id, child_frame_id, quat_xyzw, self.config)
        if wrong is not None:
            self.inputs.odometry.put_error(odom.stamp_s, wrong)
        else:
            self.inputs.odometry.put(odom)

    def put_joints(self, stamp_s: float, make: Callable[[], JointStateInput | None]) -> None:
        """A JointState: ``make()`` converts it (None: not the arm's joints, ignored)."""
        try:
            joints = make()
        except InputError as exc:
            self.inputs.joints.put_error(stamp_s, str(exc))
            return
        if joints is None:
            self.n_ignored_joint_states += 1
        else:
            self.inputs.joints.put(joints)

    # ------------------------------------------------------------------ services
    def tare(self) -> tuple[bool, str]:
        """``~tare``: the mean of the recent readings (or the next reading when none).

        Returns:
            (success, message): a mean that is non-finite or saturated is refused now.
        """
        n = self.tare_requests.request_mean()
        refused = self.tare_requests.refuse_pending(self.controller.wrench_pipeline.saturated)
        if refused is not None:
            return False, refused
        if n == 0:
            with self.lock:
                self.controller.tare()
            return True, "F/T bias is taken from the next reading"
        return True, f"F/T bias is the mean of {n} readings"

    def tare_with(self, wrench: WrenchInput) -> None:
        """``~tare_wrench``: tare with a given reading at the next cycle."""
        self.tare_requests.request(wrench.wrench_ft)

    def reset(self) -> str:
        """``~reset``: virtual state, filters and costmap."""
        with self.lock:
            self.controller.reset()
        return "virtual state, filters and costmap reset"

    def enable(self, enabled: bool) -> str:
        """``~enable``: False commands zero until enabled again."""
        with self.lock:
            self.controller.enable(bool(enabled))
        return "enabled" if enabled else "disabled: commanding zero"

    def change_params(self, params: ControllerParams, ramp_s: float = ADMITTANCE_RAMP_S) -> None:
        """New admittance gains, ramped and stability-checked (raises ParameterError)."""
        with self.lock:
            self.controller.change_params(params, ramp_s)

    def restart_clock(self) -> None:
        """The ROS clock jumped back (a restarted simulation): forget inputs and state."""
        self.inputs.clear()
        with self.lock:
            self.controller.reset()
        self._last_t_s = None
        self._last_costmap_t_s = self._last_diag_t_s = -math.inf
        self._last_status_key = None

    def clock_moved_back(self, t_s: float) -> bool:
        """Whether ``t_s`` is before the previous cycle's clock."""
        return self._last_t_s is not None and t_s < self._last_t_s

    # ------------------------------------------------------------------ one cycle
    def step(self, t_s: float) -> CycleCommands:
        """Gather the inputs of the cycle at ``t_s``, step the controller, decide the commands.

        Bad data never raises: a controller exception or a non-finite command becomes a stop.
        """
        wall0, cpu0 = time.perf_counter(), time.thread_time()
        failed = False
        inputs, node_faults, readings = self.inputs.gather(t_s)
        dt_s = self.period_s if self._last_t_s is None else t_s - self._last_t_s
        self._last_t_s = t_s
        try:
            with self.lock:
                measured = self.inputs.joints.latest()  # the arm pose of this cycle
                refused = self.tare_requests.apply(
                    self.controller, None if measured is None else measured.positions_rad
                )
                if refused is not None:
                    node_faults.append(NodeFault(StatusCode.INVALID_INPUT, "wrench", refused))
                cmd = self.controller.step(inputs, dt_s)
                enabled = self.controller.enabled
        except Exception as exc:  # a controller bug must stop the robot, not kill the node
            held = self.inputs.joints.latest()
            cmd = _zero_commands(
                np.zeros(6) if held is None else np.asarray(held.positions_rad, dtype=float)
            )
            node_faults.append(
                NodeFault(StatusCode.INVALID_INPUT, "controller", f"controller step failed: {exc}")
            )
            enabled = False
            failed = True
        status = merge_status(cmd.status, node_faults)
        twist, qdot = cmd.twist_base, cmd.joint_velocities_radps
        finite = bool(
            np.all(np.isfinite(twist))
            and np.all(np.isfinite(qdot))
            and np.all(np.isfinite(cmd.joint_positions_target_rad))
        )
        if not finite and not failed:  # the step failure stays the status, not overwritten
            fault = NodeFault(
                StatusCode.INVALID_INPUT, "controller", "controller produced a non-finite command"
            )
            status = merge_status(status, [fault])
        stop = status.is_fault or not finite or failed
        target: FloatArray | None = cmd.joint_positions_target_rad
        if stop:
            twist, qdot = np.zeros(3), np.zeros(6)
            # What is published is what the limits continue from: after the zero the command
            # ramps up again within the acceleration limits instead of jumping back to the old one.
            with self.lock:
                self.controller.limiter.reset(twist, qdot)
            # Hold where the arm was last measured; with no measurement yet, command nothing.
            held = self.inputs.joints.latest()
            target = None if held is None else held.positions_rad
        return CycleCommands(
            t_s=t_s,
            dt_s=dt_s,
            twist_base=twist,
            joint_velocities_radps=qdot,
            joint_positions_target_rad=target,
            stop=stop,
            status=status,
            commands=cmd,
            inputs=inputs,
            readings=readings,
            enabled=enabled,
            wall_start_s=wall0,
            cpu_start_s=cpu0,
        )

    def report(self, c: CycleCommands) -> CycleReport:
        """After the commands went out: ingest a deferred scan (``obstacle.scan_ingest``), record
        the loop timing (the cycle with that ingest) and assemble the status.

        ``~status`` is due in every cycle whose code, inputs, faults or enabled flag differ from
        the last status published (a fault is on the topic in the cycle it happens), in a cycle
        that publishes ``/diagnostics``, and otherwise every ``status_every``-th cycle: at most
        ``ros.status_rate_hz`` (100 Hz: every cycle of a 100 Hz loop, every 5th at 500 Hz, where
        building and serialising its 30 key/values was a quarter of the cycle).
        """
        with self.lock:  # obstacle.scan_ingest = after_commands: the cycle's scans go in now
            self.controller.ingest_pending()
        self.timing.record(c.wall_start_s, time.perf_counter() - c.wall_start_s,
                           time.thread_time() - c.cpu_start_s)
        t_s, twist = c.t_s, c.twist_base
        ros = self.config.ros
        diag = (
            ros.diagnostics_rate_hz > 0
            and t_s - self._last_diag_t_s >= 1.0 / ros.diagnostics_rate_hz
        )
        if diag:
            self._last_diag_t_s = t_s
        st = c.status
        key = (st.code, st.inputs, st.faults, c.enabled)
        self._cycles_since_status += 1
        due = (
            diag
            or key != self._last_status_key
            or self._cycles_since_status >= self.status_every
        )
        values: dict[str, object] = {}
        if due:
            self._last_status_key = key
            self._cycles_since_status = 0
            values = {
                "enabled": c.enabled,
                "t_s": t_s,
                "dt_s": c.dt_s,
                "safety_scale": c.commands.signals.safety_scale,
                "cmd_vx_mps": float(twist[0]),
                "cmd_vy_mps": float(twist[1]),
                "cmd_wz_radps": float(twist[2]),
            }
            values.update(self.timing.summary(every=10))
            for name, r in c.readings.items():
                if r.value is not None:
                    values[f"age_{name}_s"] = t_s - r.value.stamp_s
            values.update(self.inputs.counts())
        costmap = None
        if ros.costmap_rate_hz > 0 and t_s - self._last_costmap_t_s >= 1.0 / ros.costmap_rate_hz:
            self._last_costmap_t_s = t_s
            with self.lock:
                cm = self.controller.costmap
                costmap = CostmapSnapshot(
                    np.array(cm.published), np.array(cm.published_origin_m), float(cm.resolution_m)
                )
        stamp = c.inputs.wrench.stamp_s
        return CycleReport(
            status=c.status,
            values=values,
            wrench_ext=c.commands.signals.wrench_ext,
            wrench_stamp_s=max(stamp if math.isfinite(stamp) else t_s, 0.0),
            wrench_obs=c.commands.signals.wrench_obs,
            publish_diagnostics=diag,
            costmap=costmap,
            publish_status=due,
        )


def _zero_commands(hold_rad: FloatArray) -> ControllerCommands:
    return ControllerCommands(
        twist_base=np.zeros(3),
        joint_velocities_radps=np.zeros(6),
        joint_positions_target_rad=hold_rad,
        status=Status(),
        signals=ControllerSignals(),
    )


def node_setup(config_path: str | os.PathLike[str] | None,
               scenario: str = "") -> tuple[NodeConfig, Controller]:
    """The configuration and the controller a node's ``main`` starts with (ROS 1 and ROS 2 alike).

    Args:
        config_path: the node YAML (``--config``; None: the shipped ``thing.yaml``).
        scenario: ``--scenario``: a scenario whose controller overrides apply, as ``loadshare run``
            applies them (simulation only; the simulator's package is imported only then); "" for
            none.

    Raises:
        LoadshareError: a bad configuration or scenario (the node exits with code 2).
    """
    config = load_node_config(config_path)
    if scenario:
        from loadshare.sim.scenario import load_scenario  # the simulator, only when asked

        overrides = load_scenario(scenario)
        config = dataclasses.replace(
            config, controller=overrides.controller_params(config.controller)
        )
    return config, node_controller(config)


def node_controller(config: NodeConfig) -> Controller:
    """The controller of a node: it keeps the display costmap only when the node publishes it
    (``costmap_rate_hz > 0``; the field model does not read that map, so with the rate at 0
    its per-scan update is saved)."""
    return Controller(config.controller, display_costmap=config.ros.costmap_rate_hz > 0)
