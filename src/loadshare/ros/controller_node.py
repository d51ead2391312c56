"""``loadshare_node``: the loadshare controller as a ROS 1 node (thesis Fig. 6.1, Table 6.1).

A thin adapter around :class:`loadshare.controller.Controller`: subscribers convert the drivers'
messages and keep the newest of each by header stamp (:mod:`loadshare.ros.input_slots`); a loop
calls ``Controller.step`` at ``rate_hz`` on the ROS clock (``/clock`` ticks when ``use_sim_time``
is set) and publishes the base twist, the arm command (joint velocities and/or a streamed
trajectory point), F_ext, F_obs, the costmap and a status every cycle. Any fault (stale, invalid,
future-stamped or missing input, FT saturation, disabled) publishes zero base and arm velocities in
the same cycle and holds the arm at its last measured position; the status names the fault.
Services: ``~tare``, ``~reset`` (std_srvs/Trigger) and ``~enable`` (std_srvs/SetBool).

Run: ``python -m loadshare.ros.controller_node --config thing.yaml [from:=to ...]``
(console script ``loadshare_node`` = ``loadshare.ros.controller_node:main``).
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Sequence

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, WrenchStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import (
    SetBool,
    SetBoolRequest,
    SetBoolResponse,
    Trigger,
    TriggerRequest,
    TriggerResponse,
)
from trajectory_msgs.msg import JointTrajectory

from loadshare.controller import Controller
from loadshare.errors import LoadshareError
from loadshare.io_types import (
    ControllerCommands,
    ScanInput,
    Status,
)
from loadshare.kernel_cache import warm_up
from loadshare.ros import intake
from loadshare.ros.config import NodeConfig, sends_velocity
from loadshare.ros.control_msgs import follow_joint_trajectory_classes
from loadshare.ros.convert import converter as convert
from loadshare.ros.footprint_pub import publish_footprint
from loadshare.ros.input_slots import InputSlot
from loadshare.ros.node_core import (
    ControllerCore,
    CycleCommands,
    CycleReport,
    node_controller,
    node_setup,
)
from loadshare.ros.param_server import AdmittanceReload, with_server_params
from loadshare.ros.status import status_to_msg


class ControllerNode:
    """The controller node; :meth:`start` after ``rospy.init_node``, then :meth:`spin`.

    Args:
        config: controller parameters and the ROS section.
        controller: a prebuilt controller (built from ``config.controller`` when omitted).
    """

    def __init__(self, config: NodeConfig, controller: Controller | None = None) -> None:
        self.config = config
        # the ROS-agnostic part (inputs, tare, the cycle, stop on any fault, status values), shared
        # with the ROS 2 node
        self.core = ControllerCore(config, controller)
        self.controller = self.core.controller
        self.inputs = self.core.inputs
        self.period_s = self.core.period_s
        self._clock_cond = threading.Condition()
        self._clock_s: float | None = None
        self._wrench_event = threading.Event()
        self._pubs: dict[str, rospy.Publisher] = {}
        self._subs: list[rospy.Subscriber] = []
        self._services: list[rospy.Service] = []
        self.use_sim_time = False
        self._goal_cls: type = object
        self._receipts: rospy.Publisher | None = None
        self._n_goals = 0

    # ------------------------------------------------------------------ wiring
    def start(self) -> None:
        """Create publishers, subscribers and services (call after ``rospy.init_node``)."""
        topics, ros = self.config.ros.topics, self.config.ros
        self.use_sim_time = bool(rospy.get_param("/use_sim_time", False))
        pub = self._pubs
        pub["cmd_vel"] = rospy.Publisher(topics.cmd_vel, Twist, queue_size=10, tcp_nodelay=True)
        if sends_velocity(ros.arm_command):
            pub["arm_velocity"] = rospy.Publisher(
                topics.arm_velocity, Float64MultiArray, queue_size=10, tcp_nodelay=True
            )
        if ros.arm_command in ("position", "both"):
            pub["arm_trajectory"] = rospy.Publisher(
                topics.arm_trajectory, JointTrajectory, queue_size=10, tcp_nodelay=True
            )
        if ros.arm_command == "action":
            goal_cls = follow_joint_trajectory_classes()["FollowJointTrajectoryActionGoal"]
            self._goal_cls = goal_cls
            pub["arm_action"] = rospy.Publisher(
                topics.arm_action.rstrip("/") + "/goal", goal_cls, queue_size=10, tcp_nodelay=True
            )
        pub["f_ext"] = rospy.Publisher(topics.f_ext, WrenchStamped, queue_size=10)
        pub["f_obs"] = rospy.Publisher(topics.f_obs, WrenchStamped, queue_size=10)
        pub["costmap"] = rospy.Publisher(topics.costmap, OccupancyGrid, queue_size=1, latch=True)
        pub["status"] = rospy.Publisher(
            topics.status, DiagnosticArray, queue_size=50, tcp_nodelay=True
        )
        pub["diagnostics"] = rospy.Publisher(topics.diagnostics, DiagnosticArray, queue_size=10)
        pub["footprint"] = publish_footprint(self.config.controller.costmap, ros.base_frame)  # RViz
        if self.use_sim_time:
            self._receipts = rospy.Publisher(
                topics.received, Header, queue_size=200, tcp_nodelay=True
            )
        sub = self._subs
        sub.append(
            rospy.Subscriber(
                topics.wrench, WrenchStamped, self._on_wrench, queue_size=50, tcp_nodelay=True
            )
        )
        sub.append(
            rospy.Subscriber(
                topics.scan,
                LaserScan,
                self._on_scan,
                callback_args=(self.inputs.scan, "laser"),
                queue_size=5,
                tcp_nodelay=True,
            )
        )
        if topics.rear_scan:
            sub.append(
                rospy.Subscriber(
                    topics.rear_scan,
                    LaserScan,
                    self._on_scan,
                    callback_args=(self.inputs.rear_scan, "rear_laser"),
                    queue_size=5,
                    tcp_nodelay=True,
                )
            )
        sub.append(
            rospy.Subscriber(
                topics.odometry, Odometry, self._on_odometry, queue_size=50, tcp_nodelay=True
            )
        )
        sub.append(
            rospy.Subscriber(
                topics.joint_states, JointState, self._on_joints, queue_size=50, tcp_nodelay=True
            )
        )
        sub.append(
            rospy.Subscriber(topics.tare_wrench, WrenchStamped, self._on_tare_wrench, queue_size=5)
        )
        if self.use_sim_time:
            sub.append(
                rospy.Subscriber("/clock", Clock, self._on_clock, queue_size=10, tcp_nodelay=True)
            )
        self._services = [
            rospy.Service("~tare", Trigger, self._srv_tare),
            rospy.Service("~reset", Trigger, self._srv_reset),
            rospy.Service("~enable", SetBool, self._srv_enable),
        ]
        # ~reload_admittance: new gains from the parameter server (loadshare.ros.param_server)
        self._services.append(AdmittanceReload(self.core.controller, self.core.lock).service)

    def shutdown(self) -> None:
        """Unregister everything (the process may keep running, e.g. in tests)."""
        for s in self._subs:
            s.unregister()
        for srv in self._services:
            srv.shutdown("loadshare_node shutting down")
        for p in self._pubs.values():
            p.unregister()
        with self._clock_cond:
            self._clock_cond.notify_all()

    # ------------------------------------------------------------------ subscriber callbacks
    def _on_wrench(self, msg: WrenchStamped) -> None:
        intake.take_wrench(self.inputs.wrench, self.core.tare_requests, msg)
        self._wrench_event.set()
        self._receipt("wrench", msg.header)

    def _on_scan(self, msg: LaserScan, args: tuple[InputSlot[ScanInput], str]) -> None:
        slot, frame = args
        intake.take_scan(slot, msg, frame)
        self._receipt(slot.name, msg.header)

    def _on_odometry(self, msg: Odometry) -> None:
        ros = self.config.ros
        intake.take_odometry(self.inputs.odometry, msg, ros.odom_frame, ros.base_frame)
        self._receipt("odometry", msg.header)

    def _on_joints(self, msg: JointState) -> None:
        if not intake.take_joints(self.inputs.joints, msg, self.config.ros.joint_names):
            self.core.n_ignored_joint_states += 1
        self._receipt("joints", msg.header)

    def _receipt(self, name: str, header: Header) -> None:
        """With a simulated clock: tell a lock-step simulator this message is in (lockstep)."""
        if self._receipts is not None:
            self._receipts.publish(Header(stamp=header.stamp, frame_id=name))

    def _on_clock(self, msg: Clock) -> None:
        with self._clock_cond:
            self._clock_s = convert.stamp_to_s(msg.clock)
            self._clock_cond.notify_all()

    def _srv_tare(self, _req: TriggerRequest) -> TriggerResponse:
        ok, message = self.core.tare()  # a refusal is answered now, not silently next cycle
        return TriggerResponse(success=ok, message=message)

    def _on_tare_wrench(self, msg: WrenchStamped) -> None:
        """Tare with a given reading (the mean of a zeroing phase taken elsewhere)."""
        self.core.tare_with(convert.wrench_from_msg(msg))
        self._receipt("tare", msg.header)

    def _srv_reset(self, _req: TriggerRequest) -> TriggerResponse:
        return TriggerResponse(success=True, message=self.core.reset())

    def _srv_enable(self, req: SetBoolRequest) -> SetBoolResponse:
        return SetBoolResponse(success=True, message=self.core.enable(bool(req.data)))

    # ------------------------------------------------------------------ the loop
    def spin(self) -> None:
        """Run the control loop until ROS shuts down."""
        if self.use_sim_time:
            self._spin_sim_time()
        else:
            self._spin_wall_time()

    def _spin_sim_time(self) -> None:
        """Step once per control period of ``/clock`` (lock-step with a simulator that waits)."""
        t0: float | None = None
        next_tick = -math.inf
        while not rospy.is_shutdown():
            with self._clock_cond:
                c = self._clock_s
                moved_back = c is not None and self.core.clock_moved_back(c)
                if c is None or (c < next_tick - 1e-6 and not moved_back):
                    self._clock_cond.wait(0.1)
                    continue
                t = c
            if moved_back:
                rospy.logwarn("loadshare_node: ROS time moved back to %.3f s: resetting", t)
                self.core.restart_clock()
                t0 = None
            if t0 is None:
                t0 = t
            self.cycle(t)
            k = math.floor((t - t0) / self.period_s + 1e-6)
            next_tick = t0 + (k + 1) * self.period_s

    def _spin_wall_time(self) -> None:
        """Step at ``rate_hz`` on the wall clock, or on each wrench with a 1.5-period watchdog."""
        by_wrench = self.config.ros.trigger == "wrench"
        next_s = time.monotonic() + self.period_s
        while not rospy.is_shutdown():
            if by_wrench:
                deadline = time.monotonic() + 1.5 * self.period_s
                while not rospy.is_shutdown() and not self._wrench_event.wait(
                    max(0.0, deadline - time.monotonic())
                ):
                    if time.monotonic() >= deadline:
                        break
                self._wrench_event.clear()
            else:
                delay = next_s - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                next_s += self.period_s
                if (
                    next_s < time.monotonic() - self.period_s
                ):  # fell more than a period behind: realign
                    next_s = time.monotonic() + self.period_s
            if rospy.is_shutdown():
                break
            t = rospy.get_rostime().to_sec()
            if self.core.clock_moved_back(t):
                self.core.restart_clock()
            self.cycle(t)

    # ------------------------------------------------------------------ one cycle
    def cycle(self, t_s: float) -> tuple[ControllerCommands, Status]:
        """One control cycle at ROS time ``t_s``: gather, step, publish (bad data never raises)."""
        c = self.core.step(t_s)
        if "controller" in c.status.inputs and c.status.message.startswith("controller step"):
            rospy.logerr("loadshare_node: %s", c.status.message)
        self._publish_commands(c)
        self._publish_outputs(c, self.core.report(c))
        return c.commands, c.status

    # ------------------------------------------------------------------ publishing
    def _publish_commands(self, c: CycleCommands) -> None:
        self._pubs["cmd_vel"].publish(convert.twist_to_msg(c.twist_base))
        if "arm_velocity" in self._pubs:
            self._pubs["arm_velocity"].publish(
                convert.joint_velocities_to_msg(c.joint_velocities_radps)
            )
        if "arm_trajectory" not in self._pubs and "arm_action" not in self._pubs:
            return
        if c.joint_positions_target_rad is None:  # a stop with no joint measurement yet
            return
        ros = self.config.ros
        traj = convert.joint_trajectory_to_msg(
            ros.joint_names,
            c.joint_positions_target_rad,
            c.joint_velocities_radps,
            ros.trajectory_time_from_start_s,
        )
        if "arm_trajectory" in self._pubs:
            self._pubs["arm_trajectory"].publish(traj)
        if "arm_action" in self._pubs:
            # One goal per cycle; the trajectory controller preempts the previous one (thesis 6).
            self._n_goals += 1
            goal = self._goal_cls()
            goal.header.stamp = goal.goal_id.stamp = rospy.get_rostime()
            goal.goal_id.id = f"{rospy.get_name()}-{self._n_goals}"
            goal.goal.trajectory = traj
            self._pubs["arm_action"].publish(goal)

    def _publish_outputs(self, c: CycleCommands, r: CycleReport) -> None:
        ros = self.config.ros
        frame = ros.base_frame
        self._pubs["f_ext"].publish(convert.wrench_to_msg(r.wrench_ext, frame, r.wrench_stamp_s))
        self._pubs["f_obs"].publish(convert.planar_wrench_to_msg(r.wrench_obs, frame, c.t_s))
        if r.publish_status:
            msg = status_to_msg(r.status, c.t_s, r.values, hardware_id=rospy.get_name())
            self._pubs["status"].publish(msg)
        if r.publish_diagnostics:  # always with a status (ControllerCore.report)
            self._pubs["diagnostics"].publish(msg)
        if r.costmap is not None:
            cm = r.costmap
            self._pubs["costmap"].publish(
                convert.costmap_to_msg(cm.grid, cm.origin_m, cm.resolution_m, ros.odom_frame, c.t_s)
            )


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line arguments (ROS remappings ``from:=to`` already stripped)."""
    parser = argparse.ArgumentParser(prog="loadshare_node", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--config", default=None, help="node YAML (default: the shipped thing.yaml)"
    )
    parser.add_argument(
        "--scenario",
        default="",
        help="simulation only: apply this scenario's controller overrides, as `loadshare run` does",
    )
    return parser.parse_args(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``loadshare_node``; returns the exit code (2 = bad configuration)."""
    args = parse_args(rospy.myargv(list(sys.argv if argv is None else argv))[1:])
    try:
        config, controller = node_setup(args.config, args.scenario)
    except LoadshareError as exc:
        print(f"loadshare_node: {exc}", file=sys.stderr)
        return 2
    rospy.init_node("loadshare_node")
    try:  # the private namespace's parameters over the YAML (loadshare.ros.param_server)
        served = with_server_params(config)
        if served.controller != config.controller:
            config, controller = served, node_controller(served)
    except LoadshareError as exc:
        print(f"loadshare_node: {exc}", file=sys.stderr)
        return 2
    # Compile (or load) the kernels before the first cycle, as the ROS 2 node does: without it the
    # first cycles with inputs loaded the numba caches (overruns at start-up) or, in a fresh
    # install, compiled them for tens of seconds inside one cycle.
    warm_up(config.controller)
    node = ControllerNode(config, controller)
    node.start()
    rospy.loginfo(
        "loadshare_node: %.0f Hz, %s arm command, %s clock",
        node.config.controller.rate_hz,
        config.ros.arm_command,
        "simulated" if node.use_sim_time else "wall",
    )
    node.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
