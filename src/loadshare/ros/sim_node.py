"""``loadshare_sim_node``: the MuJoCo simulator behind the Thing's driver topics, on /clock.

The bridge runs one scenario with :class:`loadshare.sim.simulator.Simulator` and plays its drivers
to a ``loadshare_node`` (see :mod:`loadshare.ros.lockstep`): every control period it publishes each
sensor message the simulator delivered (FT wrench, LaserScan, Odometry, JointState, stamped with the
measurement time), then ``/clock``, waits for the controller's cmd_vel, arm command and status of
that tick, and advances the physics by one period with them. The controller cannot tell it from the
robot: it only sees the drivers' topics and a simulated clock.

Timing: as fast as the controller answers (``--realtime-factor 0``, the default, deterministic and
never dropping a cycle on a busy machine), or paced to ``factor`` × wall time. A tick whose replies
do not arrive within ``--tick-timeout-s`` keeps the previous commands and is counted
(``ros_missed_ticks``).

The order per period mirrors :func:`loadshare.sim.runner.run_scenario`, so a run over ROS matches
the in-process run (LaserScan ranges travel as float32; rounding them changed nothing in
``frontal``). Metrics are those of ``loadshare run`` (:func:`loadshare.sim.metrics.compute_metrics`)
plus ``ros_latency_ms_p50`` and ``_p99`` (wall time from publishing a tick to the cmd_vel's
arrival), ``ros_missed_ticks`` and ``ros_unacknowledged`` (sensor messages ticked without the node's
acknowledgement; ``ros_late_acknowledged`` of them were acknowledged later: slow, not lost) and
``ros_resent`` (copies re-sent while a tick waited for an acknowledgement: a message lost on the
way is re-sent every second, so it reaches the node before that tick's /clock).

Run: ``python -m loadshare.ros.sim_node --scenario frontal [--out DIR]``
(console script ``loadshare_sim_node`` = ``loadshare.ros.sim_node:main``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import rospy
from std_srvs.srv import Trigger

from loadshare.errors import LoadshareError
from loadshare.io_types import OdometryInput
from loadshare.ros.config import NodeConfig, load_node_config
from loadshare.ros.lockstep import LockstepDriver
from loadshare.ros.master import RosError
from loadshare.ros.odom_tf import OdomTfBroadcaster
from loadshare.ros.sim_core import SimBridgeCore
from loadshare.sim.runner import Result
from loadshare.sim.scenario import Scenario, load_scenario


class SimPort(LockstepDriver):
    """The lock-step driver, plus ``odom`` → ``base_link`` on ``/tf`` with each odometry message, as
    the base's drivers do (the arm's links come from robot_state_publisher on ``/joint_states``)."""

    def __init__(self, config: NodeConfig, controller_node: str = "/loadshare_node") -> None:
        super().__init__(config, controller_node=controller_node)
        self._odom_tf = OdomTfBroadcaster(config.ros.odom_frame, config.ros.base_frame)

    def publish_odometry(self, odom: OdometryInput) -> None:
        """Publish one odometry message and its transform."""
        super().publish_odometry(odom)
        self._odom_tf.send(odom)


class SimBridge:
    """One scenario, simulated and played over ROS 1 to a controller node.

    The run is :class:`loadshare.ros.sim_core.SimBridgeCore`'s (shared with ROS 2); this adds the
    rospy side: the driver topics (:class:`SimPort`), the controller's reset and tare.

    Args:
        scenario: the scenario to run.
        config: the node configuration (topics; its controller parameters: rate, robot, limits).
        seed: sensor noise seed.
        controller_node: name of the controller node (for its status topic and services).
        realtime_factor: 0 = as fast as the controller answers; otherwise pace to this × wall time.
        tick_timeout_s: wall time to wait for the replies of one tick [s].
    """

    def __init__(
        self,
        scenario: Scenario,
        config: NodeConfig,
        *,
        seed: int = 0,
        controller_node: str = "/loadshare_node",
        realtime_factor: float = 0.0,
        tick_timeout_s: float = 5.0,
    ) -> None:
        self.core = SimBridgeCore(
            scenario,
            config,
            seed=seed,
            realtime_factor=realtime_factor,
            tick_timeout_s=tick_timeout_s,
            transport="ros",
        )
        self.config = config
        self.sim = self.core.sim
        self.controller_node = "/" + controller_node.strip("/")
        self.driver: SimPort | None = None

    def connect(self, timeout_s: float = 60.0) -> None:
        """Create the driver topics, wait for the controller, reset it, send the tare reading."""
        self.driver = SimPort(self.config, controller_node=self.controller_node)
        self.driver.wait_for_controller(timeout_s)
        name = f"{self.controller_node}/reset"
        try:
            rospy.wait_for_service(name, timeout=timeout_s)
            rospy.ServiceProxy(name, Trigger)()
        except (rospy.ROSException, rospy.ServiceException) as exc:
            raise RosError(f"service {name} of the controller failed: {exc}") from None
        # The driver's zero command: the mean reading of the settling phase (as run_scenario tares).
        self.driver.publish_tare(self.sim.tare_wrench_ft, 0.0)

    def run(self, progress_every_s: float = 1.0) -> Result:
        """Run the scenario to its end (or until ROS shuts down)."""
        assert self.driver is not None, "connect() first"
        return self.core.run(
            self.driver,
            is_shutdown=rospy.is_shutdown,
            log=lambda m: rospy.loginfo("loadshare_sim: %s", m),
            warn=lambda m: rospy.logwarn("loadshare_sim: %s", m),
            progress_every_s=progress_every_s,
        )

    def close(self) -> None:
        """Unregister the driver topics."""
        if self.driver is not None:
            self.driver.close()


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line arguments (ROS remappings ``from:=to`` already stripped)."""
    p = argparse.ArgumentParser(prog="loadshare_sim_node", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True, help="built-in scenario name or scenario YAML")
    p.add_argument(
        "--config", default=None, help="node YAML shared with loadshare_node (default: thing.yaml)"
    )
    p.add_argument(
        "--out", default="", help="folder for metrics.json and recording.npz ('' = none)"
    )
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument(
        "--duration-s", type=float, default=None, help="override the scenario's duration"
    )
    p.add_argument(
        "--controller-node", default="/loadshare_node", help="name of the controller node"
    )
    p.add_argument(
        "--realtime-factor",
        type=float,
        default=0.0,
        help="0: as fast as the controller answers (lock-step); x: pace to x times wall time",
    )
    p.add_argument(
        "--tick-timeout-s", type=float, default=5.0, help="wall time to wait for one tick's replies"
    )
    p.add_argument(
        "--connect-timeout-s", type=float, default=60.0, help="wall time to wait for the controller"
    )
    return p.parse_args(list(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``loadshare_sim_node``; the exit code (2 = bad input, 1 = ROS failure)."""
    args = parse_args(rospy.myargv(list(sys.argv if argv is None else argv))[1:])
    try:
        config = load_node_config(args.config)
        scenario = load_scenario(args.scenario)
        if args.duration_s is not None:
            scenario = scenario.with_duration(args.duration_s)
        if not (math.isfinite(args.realtime_factor) and args.realtime_factor >= 0):
            raise LoadshareError(f"--realtime-factor = {args.realtime_factor}: must be >= 0")
        bridge = SimBridge(
            scenario,
            config,
            seed=args.seed,
            controller_node=args.controller_node,
            realtime_factor=args.realtime_factor,
            tick_timeout_s=args.tick_timeout_s,
        )
    except LoadshareError as exc:
        print(f"loadshare_sim_node: {exc}", file=sys.stderr)
        return 2
    rospy.init_node("loadshare_sim")
    try:
        bridge.connect(args.connect_timeout_s)
        result = bridge.run()
    except RosError as exc:
        print(f"loadshare_sim_node: {exc}", file=sys.stderr)
        return 1
    finally:
        bridge.close()
    if args.out:
        result.save(Path(args.out))
    m = result.metrics
    rospy.loginfo(
        "loadshare_sim: done: collided=%s min_clearance_m=%s ros_latency_ms_p50=%s missed=%s",
        m["collided"],
        m["min_clearance_m"],
        m["ros_latency_ms_p50"],
        m["ros_missed_ticks"],
    )
    return 0 if not result.interrupted else 1


if __name__ == "__main__":
    sys.exit(main())
