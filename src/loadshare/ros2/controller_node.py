"""``loadshare_node`` on ROS 2 (Jazzy): the controller as a lifecycle node (thesis Fig. 6.1).

The same node as the ROS 1 one (:mod:`loadshare.ros.controller_node`), on the shared adapter core
:class:`~loadshare.ros.node_core.ControllerCore`: it subscribes to the FT 300's WrenchStamped, the
LaserScan(s), Odometry and JointState with the sensor-data QoS; every cycle it publishes cmd_vel
(Twist), the arm command in the UR ROS 2 driver's conventions (``forward_velocity_controller/
commands`` Float64MultiArray and/or ``scaled_joint_trajectory_controller/joint_trajectory``, or one
``scaled_joint_trajectory_controller/follow_joint_trajectory`` goal per cycle as an action client of
control_msgs/FollowJointTrajectory, generated at set-up), F_ext,
F_obs and the status (``~/status``, DiagnosticArray), all RELIABLE; ``/diagnostics`` and the costmap
at their rates. Any fault stops in the same cycle (zero velocities, the arm held at its last
measured position). Services ``~/tare``, ``~/reset`` (std_srvs/Trigger), ``~/enable``
(std_srvs/SetBool); topic ``~/tare_wrench``.

Lifecycle: *configure* builds the controller from the declared parameters and creates the topics and
services; *activate* starts the loop; *deactivate* makes a controlled stop (zero base and arm
velocities, the arm held, status ``disabled``) and stops the loop; *cleanup* removes the topics.
``--no-autostart`` leaves the node unconfigured for a lifecycle manager (``~/change_state``).

Parameters: every key of the node YAML, by its dotted name, read-only after start; the admittance
gains ``admittance.<field>.<axis>`` change at run time (ramped, stability-checked
``Controller.change_params``); see :mod:`loadshare.ros2.parameters`.

Clock: with ``use_sim_time`` the node steps once per control period of ``/clock`` and acknowledges
each input on ``~/received`` (lock-step with :mod:`loadshare.ros2.sim_node`); otherwise it steps on
a wall timer at ``rate_hz`` (``ros.trigger: wrench``: on each wrench, the timer as a 1.5-period
watchdog).

Run (in ``.venv-ros2``): ``python -m loadshare.ros2.controller_node [--config FILE] [--ros-args ...]``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from loadshare.controller import Controller
from loadshare.errors import LoadshareError, ParameterError
from loadshare.io_types import ScanInput, Status, StatusCode
from loadshare.kernel_cache import warm_up
from loadshare.ros.config import NodeConfig, sends_velocity
from loadshare.ros.input_slots import InputSlot
from loadshare.ros.node_core import (
    ControllerCore,
    CycleCommands,
    CycleReport,
    node_controller,
    node_setup,
)
from loadshare.ros.status_core import STATUS_NAME, diagnostic_level, status_pairs
from loadshare.ros.status_core import status_values as status_values  # re-exported (clients)
from loadshare.ros2 import qos
from loadshare.ros2.convert import converter as convert
from loadshare.ros2.env import default_config_path
from loadshare.ros2.parameters import (
    RAMP_PARAM,
    admittance_with,
    config_from_parameters,
    parameter_specs,
    with_admittance,
)

NODE_NAME = "loadshare_node"


def follow_joint_trajectory_type() -> Any:
    """control_msgs/action/FollowJointTrajectory (generated at set-up: there is no wheel).

    Raises:
        ParameterError: not built in this environment (naming how to build it).
    """
    try:
        from control_msgs.action import FollowJointTrajectory
    except ImportError as exc:
        raise ParameterError(
            "ros.arm_command",
            "action",
            "needs control_msgs/FollowJointTrajectory, which is not built here: run "
            "`bash scripts/build_ros2_interfaces.sh` (or use velocity, position or both)",
        ) from exc
    return FollowJointTrajectory


def private(topic: str) -> str:
    """A config topic in ROS 2 spelling: ``~status`` → ``~/status`` (others unchanged)."""
    return "~/" + topic[1:].lstrip("/") if topic.startswith("~") else topic


def status_to_msg(
    status: Status, stamp_s: float, values: dict[str, object], hardware_id: str
) -> DiagnosticArray:
    """One DiagnosticArray with the controller's status entry (the ROS 1 node's layout)."""
    entry = DiagnosticStatus(
        level=bytes([diagnostic_level(status.code)]),
        name=STATUS_NAME,
        message=status.message or status.code.value,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in status_pairs(status, values)],
    )
    msg = DiagnosticArray(status=[entry])
    msg.header.stamp = convert.time_from_s(stamp_s)
    return msg


class ControllerNode(LifecycleNode):
    """The controller as an rclpy lifecycle node.

    Args:
        config: the node configuration (its values become the declared parameters' defaults).
        controller: a prebuilt controller for the first configure (built from the parameters
            otherwise).
        **kwargs: passed to :class:`rclpy.lifecycle.LifecycleNode` (``parameter_overrides``, ...).
    """

    def __init__(
        self,
        config: NodeConfig,
        controller: Controller | None = None,
        node_name: str = NODE_NAME,
        **kwargs: Any,
    ) -> None:
        super().__init__(node_name, **kwargs)
        self.base_config = config
        self.config = config
        self._prebuilt = controller
        self.core: ControllerCore | None = None
        self.active = False
        self.use_sim_time = False
        self._own_pubs: dict[str, Any] = {}
        self._own_subs: list[Any] = []
        self._own_services: list[Any] = []
        self._own_timers: list[Any] = []
        self._action_type: Any = None
        self._action_client: ActionClient | None = None
        self.n_goals_sent = 0
        self._clock_t0_s: float | None = None
        self._next_tick_s = -math.inf
        self._last_cycle_wall_s = -math.inf
        self._admittance = config.controller.admittance
        self._dynamic: set[str] = set()
        self._declared: list[str] = []
        for spec in parameter_specs(config):
            d = ParameterDescriptor(description=spec.description, read_only=not spec.dynamic)
            if spec.bounds is not None:
                lo, hi = spec.bounds
                d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
            self.declare_parameter(spec.name, spec.value, d)
            self._declared.append(spec.name)
            if spec.dynamic:
                self._dynamic.add(spec.name)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the controller from the parameters; create topics and services."""
        values = {n: self.get_parameter(n).value for n in self._declared if n != RAMP_PARAM}
        try:
            self.config = config_from_parameters(self.base_config, values)
            if self.config.ros.arm_command == "action":
                self._action_type = follow_joint_trajectory_type()
            controller = self._prebuilt
            if controller is None or controller.params != self.config.controller:
                controller = node_controller(self.config)
            self._prebuilt = None
        except LoadshareError as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._admittance = self.config.controller.admittance
        self.core = ControllerCore(self.config, controller)
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self._create_entities()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the loop (from a fresh clock: the first cycle has the nominal dt)."""
        assert self.core is not None
        self.core.restart_clock()
        self._clock_t0_s, self._next_tick_s = None, -math.inf
        self.active = True
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Controlled stop: zero base and arm velocities, hold the arm, status ``disabled``."""
        self.active = False
        self.controlled_stop("deactivated: commanding zero")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Remove topics, services and timers."""
        self._destroy_entities()
        self.core = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop (when active) and remove everything."""
        if self.active:
            self.active = False
            self.controlled_stop("shutting down: commanding zero")
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def controlled_stop(self, message: str) -> None:
        """Publish zero base and arm velocities, the held arm position, and a ``disabled`` status."""
        if self.core is None or "cmd_vel" not in self._own_pubs:
            return
        t_s = self._now_s()
        held = self.core.inputs.joints.latest()
        zero6 = np.zeros(6)
        self._own_pubs["cmd_vel"].publish(convert.twist_to_msg(np.zeros(3)))
        if "arm_velocity" in self._own_pubs:
            self._own_pubs["arm_velocity"].publish(convert.joint_velocities_to_msg(zero6))
        if held is not None:
            self._send_positions(held.positions_rad, zero6)
        status = Status(code=StatusCode.DISABLED, message=message, faults=("disabled",))
        msg = status_to_msg(status, t_s, {"enabled": False, "active": False}, self._hardware_id())
        self._own_pubs["status"].publish(msg)
        self._own_pubs["diagnostics"].publish(msg)

    # ------------------------------------------------------------------ wiring
    def _create_entities(self) -> None:
        assert self.core is not None
        t, ros = self.config.ros.topics, self.config.ros
        pub = self._own_pubs
        pub["cmd_vel"] = self.create_publisher(Twist, t.cmd_vel, qos.COMMAND)
        if sends_velocity(ros.arm_command):
            pub["arm_velocity"] = self.create_publisher(
                Float64MultiArray, t.arm_velocity, qos.COMMAND
            )
        if ros.arm_command in ("position", "both"):
            pub["arm_trajectory"] = self.create_publisher(
                JointTrajectory, t.arm_trajectory, qos.COMMAND
            )
        if ros.arm_command == "action":
            # goals, cancel and result are services, feedback and status topics (rclpy's defaults)
            self._action_client = ActionClient(self, self._action_type, t.arm_action)
        pub["f_ext"] = self.create_publisher(WrenchStamped, private(t.f_ext), qos.COMMAND)
        pub["f_obs"] = self.create_publisher(WrenchStamped, private(t.f_obs), qos.COMMAND)
        pub["costmap"] = self.create_publisher(OccupancyGrid, private(t.costmap), qos.LATCHED)
        pub["status"] = self.create_publisher(DiagnosticArray, private(t.status), qos.STATUS)
        pub["diagnostics"] = self.create_publisher(DiagnosticArray, t.diagnostics, qos.COMMAND)
        if self.use_sim_time:
            pub["received"] = self.create_publisher(Header, private(t.received), qos.RECEIPTS)
        core = self.core
        sub = self._own_subs
        sub.append(self.create_subscription(WrenchStamped, t.wrench, self._on_wrench, qos.SENSOR))
        sub.append(
            self.create_subscription(
                LaserScan, t.scan, lambda m: self._on_scan(m, core.inputs.scan, "laser"), qos.SENSOR
            )
        )
        if t.rear_scan:
            sub.append(
                self.create_subscription(
                    LaserScan,
                    t.rear_scan,
                    lambda m: self._on_scan(m, core.inputs.rear_scan, "rear_laser"),
                    qos.SENSOR,
                )
            )
        sub.append(self.create_subscription(Odometry, t.odometry, self._on_odometry, qos.SENSOR))
        sub.append(
            self.create_subscription(JointState, t.joint_states, self._on_joints, qos.SENSOR)
        )
        sub.append(
            self.create_subscription(
                WrenchStamped, private(t.tare_wrench), self._on_tare_wrench, qos.COMMAND
            )
        )
        if self.use_sim_time:
            sub.append(self.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK))
        else:
            period = core.period_s / (2.0 if ros.trigger == "wrench" else 1.0)
            self._own_timers.append(self.create_timer(period, self._on_timer))
        self._own_services = [
            self.create_service(Trigger, "~/tare", self._srv_tare),
            self.create_service(Trigger, "~/reset", self._srv_reset),
            self.create_service(SetBool, "~/enable", self._srv_enable),
        ]

    def _destroy_entities(self) -> None:
        for timer in self._own_timers:
            self.destroy_timer(timer)
        for s in self._own_subs:
            self.destroy_subscription(s)
        for srv in self._own_services:
            self.destroy_service(srv)
        for p in self._own_pubs.values():
            self.destroy_publisher(p)
        if self._action_client is not None:
            self._action_client.destroy()
            self._action_client = None
        self._own_timers, self._own_subs, self._own_services, self._own_pubs = [], [], [], {}

    def _hardware_id(self) -> str:
        return self.get_fully_qualified_name()

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Admittance gains: ramp to the new set over ``admittance_ramp_s`` (refused when invalid or
        unstable)."""
        changes = {p.name: p.value for p in params if p.name in self._dynamic}
        ramp_s = float(changes.pop(RAMP_PARAM, self.get_parameter(RAMP_PARAM).value))
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = admittance_with(self._admittance, changes)
            if self.core is not None:
                self.core.change_params(with_admittance(self.core.controller.params, new), ramp_s)
        except LoadshareError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._admittance = new
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks
    def _receipt(self, name: str, header: Header) -> None:
        """With a simulated clock: tell a lock-step simulator this message is in."""
        pub = self._own_pubs.get("received")
        if pub is not None:
            pub.publish(Header(stamp=header.stamp, frame_id=name))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        assert self.core is not None
        self.core.put_wrench(convert.wrench_from_msg(msg), msg.header.frame_id)
        self._receipt("wrench", msg.header)
        if self.active and not self.use_sim_time and self.config.ros.trigger == "wrench":
            self._cycle(self._now_s())

    def _on_scan(self, msg: LaserScan, slot: InputSlot[ScanInput], frame: str) -> None:
        assert self.core is not None
        self.core.put_scan(
            slot,
            convert.stamp_to_s(msg.header.stamp),
            lambda: convert.scan_from_msg(msg, frame),
            frame_id=msg.header.frame_id,
            expected_frame=frame,
        )
        self._receipt(slot.name, msg.header)

    def _on_odometry(self, msg: Odometry) -> None:
        assert self.core is not None
        q = msg.pose.pose.orientation
        self.core.put_odometry(
            convert.odometry_from_msg(msg),
            msg.header.frame_id,
            msg.child_frame_id,
            (q.x, q.y, q.z, q.w),
        )
        self._receipt("odometry", msg.header)

    def _on_joints(self, msg: JointState) -> None:
        assert self.core is not None
        names = self.config.ros.joint_names
        self.core.put_joints(
            convert.stamp_to_s(msg.header.stamp), lambda: convert.joints_from_msg(msg, names)
        )
        self._receipt("joints", msg.header)

    def _on_tare_wrench(self, msg: WrenchStamped) -> None:
        assert self.core is not None
        self.core.tare_with(convert.wrench_from_msg(msg))
        self._receipt("tare", msg.header)

    def _on_clock(self, msg: Clock) -> None:
        """Lock-step: one cycle per control period of /clock (a clock that moved back restarts)."""
        if not self.active or self.core is None:
            return
        t = convert.stamp_to_s(msg.clock)
        if self.core.clock_moved_back(t):
            self.get_logger().warning(f"ROS time moved back to {t:.3f} s: resetting")
            self.core.restart_clock()
            self._clock_t0_s, self._next_tick_s = None, -math.inf
        if t < self._next_tick_s - 1e-6:
            return
        if self._clock_t0_s is None:
            self._clock_t0_s = t
        self._cycle(t)
        k = math.floor((t - self._clock_t0_s) / self.core.period_s + 1e-6)
        self._next_tick_s = self._clock_t0_s + (k + 1) * self.core.period_s

    def _on_timer(self) -> None:
        if not self.active or self.core is None:
            return
        # with the wrench trigger the FT sensor clocks the loop: step here only as its watchdog
        since_s = time.perf_counter() - self._last_cycle_wall_s
        if self.config.ros.trigger == "wrench" and since_s < 1.5 * self.core.period_s:
            return
        t = self._now_s()
        if self.core.clock_moved_back(t):
            self.core.restart_clock()
        self._cycle(t)

    def _srv_tare(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        assert self.core is not None
        resp.success, resp.message = self.core.tare()
        return resp

    def _srv_reset(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        assert self.core is not None
        resp.success, resp.message = True, self.core.reset()
        return resp

    def _srv_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        assert self.core is not None
        resp.success, resp.message = True, self.core.enable(bool(req.data))
        return resp

    # ------------------------------------------------------------------ one cycle
    def _cycle(self, t_s: float) -> CycleCommands:
        assert self.core is not None
        self._last_cycle_wall_s = time.perf_counter()
        c = self.core.step(t_s)
        self._publish_commands(c)
        self._publish_report(c, self.core.report(c))
        return c

    def _publish_commands(self, c: CycleCommands) -> None:
        pubs = self._own_pubs
        pubs["cmd_vel"].publish(convert.twist_to_msg(c.twist_base))
        if "arm_velocity" in pubs:
            pubs["arm_velocity"].publish(convert.joint_velocities_to_msg(c.joint_velocities_radps))
        if c.joint_positions_target_rad is not None:
            self._send_positions(c.joint_positions_target_rad, c.joint_velocities_radps)

    def _send_positions(self, positions_rad: np.ndarray, velocities_radps: np.ndarray) -> None:
        """The arm's position command: a streamed trajectory point and/or an action goal."""
        pubs, ros = self._own_pubs, self.config.ros
        if "arm_trajectory" not in pubs and self._action_client is None:
            return
        traj = convert.joint_trajectory_to_msg(
            ros.joint_names, positions_rad, velocities_radps, ros.trajectory_time_from_start_s
        )
        if "arm_trajectory" in pubs:
            pubs["arm_trajectory"].publish(traj)
        if self._action_client is not None:
            # One goal per cycle; the trajectory controller replaces the running one with it (the
            # ROS 1 node's convention, as the thesis streamed positions). The result is not awaited.
            self.n_goals_sent += 1
            self._action_client.send_goal_async(self._action_type.Goal(trajectory=traj))

    def _publish_report(self, c: CycleCommands, r: CycleReport) -> None:
        pubs, ros = self._own_pubs, self.config.ros
        frame = ros.base_frame
        pubs["f_ext"].publish(convert.wrench_to_msg(r.wrench_ext, frame, r.wrench_stamp_s))
        pubs["f_obs"].publish(convert.planar_wrench_to_msg(r.wrench_obs, frame, c.t_s))
        if r.publish_status:
            msg = status_to_msg(r.status, c.t_s, r.values, self._hardware_id())
            pubs["status"].publish(msg)
        if r.publish_diagnostics:  # always with a status (ControllerCore.report)
            pubs["diagnostics"].publish(msg)
        if r.costmap is not None:
            cm = r.costmap
            pubs["costmap"].publish(
                convert.costmap_to_msg(cm.grid, cm.origin_m, cm.resolution_m, ros.odom_frame, c.t_s)
            )


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line arguments (``--ros-args ...`` already stripped)."""
    parser = argparse.ArgumentParser(prog="loadshare_node", description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None, help="node YAML (default: the ROS 2 thing.yaml)")
    parser.add_argument(
        "--scenario",
        default="",
        help="simulation only: apply this scenario's controller overrides, as `loadshare run` does",
    )
    parser.add_argument(
        "--no-autostart",
        action="store_true",
        help="stay unconfigured (a lifecycle manager configures and activates the node)",
    )
    return parser.parse_args(list(argv))


def _raise_keyboard_interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; the exit code (2 = bad configuration)."""
    args_all = list(sys.argv if argv is None else argv)
    args = parse_args(rclpy.utilities.remove_ros_args(args_all)[1:])
    try:
        config, controller = node_setup(args.config or default_config_path(), args.scenario)
    except LoadshareError as exc:
        print(f"loadshare_node: {exc}", file=sys.stderr)
        return 2
    warm_up(config.controller)
    # Ctrl-C is ours: the controlled stop is published before the context goes down.
    rclpy.init(args=args_all, signal_handler_options=SignalHandlerOptions.NO)
    node = ControllerNode(config, controller)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        if not args.no_autostart:
            if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                code = 2
                return code
            node.trigger_activate()
            node.get_logger().info(
                f"{config.controller.rate_hz:.0f} Hz, {config.ros.arm_command} arm command, "
                f"{'simulated' if node.use_sim_time else 'wall'} clock"
            )
        while rclpy.ok():  # in short waits: a signal is only handled between them
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node.active:
            node.active = False
            node.controlled_stop("shutting down: commanding zero")
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
