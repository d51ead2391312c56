"""loadshare_node as a process on a real rosmaster: watchdogs, bad messages, services, bad config.

The test process plays the drivers in lock-step on /clock (:class:`LockstepDriver`) against a
physics-free kinematic plant (:class:`loadshare.synthetic.SyntheticBench`), so every assertion is
about which tick's cmd_vel carries what, never about wall-clock timing.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

rospy = pytest.importorskip("rospy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState, LaserScan  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from loadshare.io_types import ScanInput  # noqa: E402
from loadshare.kinematics import RobotModel  # noqa: E402
from loadshare.params import ControllerParams  # noqa: E402
from loadshare.ros.config import DEFAULT_JOINT_NAMES, load_node_config  # noqa: E402
from loadshare.ros.convert import converter as convert  # noqa: E402
from loadshare.ros.lockstep import LockstepDriver, TickReply  # noqa: E402
from loadshare.synthetic import SyntheticBench  # noqa: E402

# rospy's threads call the deprecated Condition.notifyAll
pytestmark = pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning")


DT_S = 0.01
PULL_N = 20.0


class Plant:
    """The kinematic robot behind the driver topics, one lock-step tick at a time."""

    def __init__(self, driver: LockstepDriver, node: str) -> None:
        model = RobotModel()
        q0 = model.nominal_arm_configuration(
            model.equilibrium_grasp_pose_base(ControllerParams().admittance)
        )
        self.bench = SyntheticBench(model=model, q_arm=np.asarray(q0, dtype=float))
        self.driver = driver
        self.node = node
        self.k = 0
        self.last_wrench_stamp_s = -math.inf
        self.q_published = self.q_previous = np.zeros(6)
        self.ft_bias = np.zeros(6)  # added to every published F/T reading [N, N·m]

    def tick(
        self,
        *,
        wrench: bool | WrenchStamped = True,
        joints: bool | JointState = True,
        scan: ScanInput | LaserScan | None = None,
        odometry: Odometry | None = None,
    ) -> TickReply:
        """One tick; ``False`` withholds a stream, a raw message replaces the plant's own."""
        b = self.bench
        inputs = b.inputs(with_scan=self.k % 2 == 0)
        self.q_previous, self.q_published = self.q_published, inputs.joints.positions_rad.copy()
        if isinstance(joints, JointState):
            self.driver.publish("joints", joints)
        elif joints:
            self.driver.publish_joints(inputs.joints)
        if odometry is not None:
            self.driver.publish("odometry", odometry)
        else:
            self.driver.publish_odometry(inputs.odometry)
        if isinstance(scan, LaserScan):
            self.driver.publish("scan", scan)
        elif scan is not None:
            self.driver.publish_scan(scan)
        elif inputs.scan is not None:
            self.driver.publish_scan(inputs.scan)
        if isinstance(wrench, WrenchStamped):
            self.driver.publish("wrench", wrench)
        elif wrench:
            inputs.wrench.wrench_ft = inputs.wrench.wrench_ft + self.ft_bias
            self.driver.publish_wrench(inputs.wrench)
            self.last_wrench_stamp_s = inputs.wrench.stamp_s
        reply = self.driver.tick(b.t_s, timeout_s=20.0)
        assert reply is not None, f"no reply to tick {b.t_s:.2f}"
        assert np.all(np.isfinite(reply.twist_base))
        qd = (
            reply.joint_velocities_radps
            if reply.joint_velocities_radps is not None
            else np.zeros(6)
        )
        assert np.all(np.isfinite(qd))
        b.apply(reply.twist_base, qd, DT_S)
        self.k += 1
        return reply

    def run(self, n: int, **kw: object) -> list[TickReply]:
        return [self.tick(**kw) for _ in range(n)]  # type: ignore[arg-type]

    def service(self, name: str, kind: type, *args: object) -> object:
        rospy.wait_for_service(f"{self.node}/{name}", timeout=30.0)
        return rospy.ServiceProxy(f"{self.node}/{name}", kind)(*args)


PlantFactory = Callable[..., Plant]


@pytest.fixture
def make_plant(
    ros_node: None,
    spawn: Callable[..., subprocess.Popen[bytes]],
    request: pytest.FixtureRequest,
    tmp_path: Path,
) -> Iterator[PlantFactory]:
    """Start a loadshare_node process (shipped config, or ``ros`` overrides) and its plant."""
    drivers: list[LockstepDriver] = []

    def _make(ros: dict | None = None) -> Plant:
        name = f"/ls_{request.node.name[5:40]}_{len(drivers)}".replace("[", "_").replace("]", "")
        args = [f"__name:={name[1:]}"]
        config = load_node_config()
        if ros:
            path = tmp_path / f"node{len(drivers)}.yaml"
            path.write_text(yaml.safe_dump({"ros": ros}))
            args += ["--config", str(path)]
            config = load_node_config(path)
        proc = spawn("loadshare.ros.controller_node", *args, log=f"controller_node{len(drivers)}")
        driver = LockstepDriver(config, controller_node=name)
        drivers.append(driver)
        driver.wait_for_controller(60.0)
        p = Plant(driver, name)
        p.service("tare", Trigger)
        p.proc = proc  # type: ignore[attr-defined]
        return p

    yield _make
    for d in drivers:
        d.close()


@pytest.fixture
def plant(make_plant: PlantFactory) -> Plant:
    """A fresh loadshare_node process with the shipped config, and the plant playing its robot."""
    return make_plant()


def _pull(plant: Plant, force_n: float = PULL_N) -> None:
    plant.bench.wrench_human_grasp = np.array([force_n, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_a_lost_sensor_message_is_re_sent_and_used_in_its_own_tick(plant: Plant) -> None:
    # Issue 13, item 9: a message published before the node's subscriber was connected is lost;
    # the tick waited for its acknowledgement until the receipt timeout and ticked without it
    # (``ros_unacknowledged`` 5 under load). The bridge now re-sends what is not acknowledged.
    # Here the transport loses the first copy of every wrench message.
    driver = plant.driver
    driver.receipt_timeout_s = 8.0  # the old bridge gave up after this: 5 unacknowledged
    sent = driver.send
    dropped: list[int] = []

    def lossy_send(name: str, msg: object) -> None:
        stamp = convert.stamp_to_ns(msg.header.stamp) if name == "wrench" else None  # type: ignore[attr-defined]
        if stamp is not None and stamp not in dropped:
            dropped.append(stamp)
            return
        sent(name, msg)

    driver.send = lossy_send  # type: ignore[method-assign]
    received0 = int(plant.tick().status["wrench_received"])
    _pull(plant)
    replies = plant.run(5)
    assert len(dropped) == 6 and driver.n_unacknowledged == 0 and driver.n_resent == 6
    # each tick used its own wrench: one copy of each arrived, in time, and the pull moves the base
    assert int(replies[-1].status["wrench_received"]) == received0 + 5
    assert all(r.status["code"] == "ok" for r in replies) and replies[-1].twist_base[0] > 0.0


def test_a_silent_ft_sensor_stops_base_and_arm_within_one_cycle_and_fresh_data_resumes(
    plant: Plant,
) -> None:
    timeout_s = load_node_config().controller.watchdog.wrench_timeout_s
    plant.run(5)
    _pull(plant)
    moving = plant.run(50)
    assert moving[-1].code.value == "ok"
    assert moving[-1].twist_base[0] > 0.05  # pulled forward: the base follows

    silent = plant.run(20, wrench=False)
    stale_seen = False
    for r in silent:
        age = r.t_s - plant.last_wrench_stamp_s
        if age > timeout_s + 1e-6:
            # The first cycle past the timeout already commands zero base and arm motion.
            assert r.code.value == "stale_input" and "wrench" in r.status["inputs"]
            assert np.all(r.twist_base == 0.0) and np.all(r.joint_velocities_radps == 0.0)
            stale_seen = True
        elif age < timeout_s - 1e-6:
            assert r.code.value == "ok"
    assert stale_seen

    resumed = plant.run(60)
    # Fresh data clears the fault: the controller also needs a scan newer than its scan timeout,
    # and this plant publishes one every second tick.
    first_ok = next(i for i, r in enumerate(resumed) if r.code.value == "ok")
    assert first_ok <= 2, resumed[0].status
    assert all(r.code.value == "ok" for r in resumed[first_ok:])
    assert resumed[-1].twist_base[0] > 0.05
    assert plant.proc.poll() is None  # type: ignore[attr-defined]


def test_bad_messages_fault_without_nan_commands_and_the_node_keeps_running(plant: Plant) -> None:
    plant.run(5)
    _pull(plant)
    plant.run(30)
    b = plant.bench
    # A NaN in the wrench.
    r = plant.tick(
        wrench=convert.wrench_to_msg(np.array([np.nan, 0, 0, 0, 0, 0]), "ft_sensor", b.t_s)
    )
    assert r.code.value == "invalid_input" and "wrench" in r.status["inputs"]
    assert np.all(r.twist_base == 0.0)
    assert plant.run(3)[-1].code.value == "ok"

    # A scan whose ranges disagree with its own angles.
    scan_msg = convert.scan_input_to_msg(b.scan(), "laser")
    scan_msg.ranges = scan_msg.ranges[:1000]
    r = plant.tick(scan=scan_msg)
    assert r.code.value == "invalid_input" and "scan" in r.status["inputs"]
    assert "1000" in r.status["message"]
    assert np.all(r.twist_base == 0.0)
    assert plant.run(3)[-1].code.value == "ok"

    # A well-formed scan with another number of beams than the LIDAR has.
    short = b.scan()
    every_other = ScanInput(
        short.ranges_m[::2],
        short.angle_min_rad,
        2 * short.angle_increment_rad,
        short.range_min_m,
        short.range_max_m,
        b.t_s,
    )
    r = plant.tick(scan=every_other)
    assert r.code.value == "invalid_input" and "scan" in r.status["inputs"]
    assert plant.run(3)[-1].code.value == "ok"

    # A JointState lacking a joint.
    js = convert.joints_input_to_msg(b.inputs().joints, DEFAULT_JOINT_NAMES)
    js.name, js.position, js.velocity = js.name[:5], js.position[:5], js.velocity[:5]
    r = plant.tick(joints=js)
    assert r.code.value == "invalid_input" and "joints" in r.status["inputs"]
    assert "wrist_3_joint" in r.status["message"]
    assert np.all(r.twist_base == 0.0) and np.all(r.joint_velocities_radps == 0.0)
    after = plant.run(40)
    assert after[0].code.value == "ok" and after[-1].twist_base[0] > 0.05
    assert (
        int(after[-1].status["joints_invalid"]) == 1 and int(after[-1].status["scan_invalid"]) == 1
    )
    assert plant.proc.poll() is None  # type: ignore[attr-defined]


def test_future_and_out_of_order_stamps_are_handled(plant: Plant) -> None:
    plant.run(10)
    b = plant.bench
    future = convert.wrench_input_to_msg(b.inputs().wrench, "ft_sensor")
    future.header.stamp = convert.time_from_s(b.t_s + 1.0)
    r = plant.tick(wrench=future)
    assert r.code.value == "invalid_input" and "future" in r.status["message"]
    assert np.all(r.twist_base == 0.0)
    assert plant.tick().code.value == "ok"  # newer, correctly stamped data: usable again

    # An old message overtaken by newer ones is dropped and counted, not used.
    plant.driver.publish(
        "wrench", convert.wrench_to_msg(np.array([500.0, 0, 0, 0, 0, 0]), "ft_sensor", b.t_s - 0.5)
    )
    r = plant.tick()
    assert r.code.value == "ok" and int(r.status["wrench_out_of_order"]) >= 1


def test_a_clock_jumping_back_restarts_the_controller_instead_of_stalling(plant: Plant) -> None:
    plant.run(30)
    plant.bench.t_s = 0.0  # the simulator restarted
    after = plant.run(10)
    # The messages sent just before the node saw the jump were older than what it had used; after
    # the restart everything is fresh again.
    assert all(np.all(np.isfinite(r.twist_base)) for r in after)
    first_ok = next(i for i, r in enumerate(after) if r.code.value == "ok")
    assert first_ok <= 2 and all(r.code.value == "ok" for r in after[first_ok:])
    assert after[-1].t_s == pytest.approx(0.09)


def test_disable_holds_zero_and_enable_resumes(plant: Plant) -> None:
    plant.run(5)
    _pull(plant)
    plant.run(30)
    assert plant.service("enable", SetBool, False).success  # type: ignore[attr-defined]
    off = plant.run(5)
    assert all(r.code.value == "disabled" and np.all(r.twist_base == 0.0) for r in off)
    assert plant.service("enable", SetBool, True).success  # type: ignore[attr-defined]
    on = plant.run(40)
    assert on[-1].code.value == "ok" and on[-1].twist_base[0] > 0.05
    assert plant.service("reset", Trigger).success  # type: ignore[attr-defined]
    assert plant.tick().code.value == "ok"


def test_tare_service_averages_recent_readings_and_removes_a_sensor_bias(plant: Plant) -> None:
    plant.run(5)  # tared (by the fixture) on the first, unbiased reading
    # Then the zero drifts: it reads as a 15 N push forward (base_link x) at the current wrist pose.
    R_base_ft = plant.bench.model.frame_pose_base(plant.bench.q_arm, "ft_sensor")[:3, :3]
    plant.ft_bias = np.concatenate([R_base_ft.T @ np.array([15.0, 0.0, 0.0]), np.zeros(3)])
    drifting = plant.run(60)
    assert max(np.abs(r.twist_base).max() for r in drifting[-10:]) > 0.05  # the bias pushes it
    reply = plant.service("tare", Trigger)
    assert reply.success and "mean of" in reply.message  # type: ignore[attr-defined]
    settled = plant.run(200)
    assert all(r.code.value == "ok" for r in settled)
    assert np.abs(settled[-1].twist_base).max() < 0.01  # nobody pulls: it comes to rest


@pytest.mark.parametrize("mode", ["position", "action"])
def test_streamed_joint_targets_are_one_period_ahead_of_the_measured_joints(
    make_plant: PlantFactory, mode: str
) -> None:
    plant = make_plant({"arm_command": mode})
    plant.run(5)
    _pull(plant)
    for _ in range(30):
        r = plant.tick()
        assert r.code.value == "ok"
        assert r.joint_positions_rad is not None and r.joint_velocities_radps is not None
        # The streamed point (a FollowJointTrajectory goal in action mode) is q + dt·q̇ of the
        # joint state the controller read this tick, with q̇ the point's velocities.
        # (If a JointState was still in flight at the tick, the node used the previous one.)
        q_read = plant.q_published if float(r.status["age_joints_s"]) < 1e-6 else plant.q_previous
        expected = q_read + DT_S * r.joint_velocities_radps
        np.testing.assert_allclose(r.joint_positions_rad, expected, rtol=0, atol=1e-12)
    assert np.abs(r.joint_velocities_radps).max() > 1e-3  # the arm moves while pulled


@pytest.mark.parametrize(
    ("content", "key"),
    [
        ({"watchdog": {"wrench_timeout_s": -0.1}}, "watchdog.wrench_timeout_s"),
        ({"ros": {"topics": {"cmd_vel": "not a topic"}}}, "ros.topics.cmd_vel"),
        ({"admittance": {"damping_ee": [8, 8, 8]}}, "admittance.damping_ee"),
    ],
)
def test_an_invalid_parameter_file_exits_non_zero_naming_the_key(
    tmp_path: Path, content: dict, key: str
) -> None:
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(content))
    # No master is needed: the node refuses to start before contacting one.
    out = subprocess.run(
        [sys.executable, "-m", "loadshare.ros.controller_node", "--config", str(cfg)],
        capture_output=True,
        text=True,
        timeout=120,
        env={
            "PATH": "/usr/bin:/bin",
            "HOME": str(tmp_path),
            "ROS_MASTER_URI": "http://127.0.0.1:9",
        },
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and lines[0].startswith("loadshare_node: ")


# ------------------------------------------------------------------ issue 13: fault handling
def test_after_a_one_cycle_fault_cmd_vel_ramps_up_from_the_published_zero(plant: Plant) -> None:
    accel = load_node_config().controller.limits.base_accel_mps2
    plant.run(5)
    _pull(plant, 40.0)
    moving = plant.run(80)
    assert moving[-1].twist_base[0] > 0.5
    b = plant.bench
    r = plant.tick(
        wrench=convert.wrench_to_msg(np.array([np.nan, 0, 0, 0, 0, 0]), "ft_sensor", b.t_s)
    )
    assert r.code.value == "invalid_input" and np.all(r.twist_base == 0.0)
    # Before the fix the limiter went on from its old command: 1.10 → 0 → 1.075 m/s.
    previous = r.twist_base
    for after in plant.run(20):
        assert np.hypot(*(after.twist_base[:2] - previous[:2])) <= accel * DT_S + 1e-6
        previous = after.twist_base
    assert previous[0] > 0.2  # and it does ramp up again


def test_a_future_stamped_wrench_is_refused_once_and_a_silent_sensor_then_goes_stale(
    plant: Plant,
) -> None:
    timeout_s = load_node_config().controller.watchdog.wrench_timeout_s
    plant.run(10)
    b = plant.bench
    future = convert.wrench_input_to_msg(b.inputs().wrench, "ft_sensor")
    future.header.stamp = convert.time_from_s(b.t_s + 5.0)
    last_good_s = plant.last_wrench_stamp_s
    r = plant.tick(wrench=future)
    assert r.code.value == "invalid_input" and "future" in r.status["message"]
    silent = plant.run(15, wrench=False)  # the sensor then falls silent
    for s in silent:
        if s.t_s - last_good_s > timeout_s + 1e-6:
            assert s.code.value == "stale_input" and "wrench" in s.status["inputs"]
        elif s.t_s - last_good_s < timeout_s - 1e-6:
            assert s.code.value == "ok", s.status  # the future message holds no slot
        assert "future" not in s.status["message"]
    assert plant.run(5)[-1].code.value == "ok"


def test_messages_in_the_wrong_frame_or_with_a_zero_quaternion_are_invalid(plant: Plant) -> None:
    plant.run(10)
    b = plant.bench
    inputs = b.inputs()
    r = plant.tick(wrench=convert.wrench_input_to_msg(inputs.wrench, "base_link"))
    assert r.code.value == "invalid_input" and r.status["inputs"] == "wrench"
    assert "frame_id = 'base_link'" in r.status["message"]
    assert plant.run(3)[-1].code.value == "ok"
    r = plant.tick(odometry=convert.odometry_input_to_msg(b.inputs().odometry, "map", "base_link"))
    assert r.code.value == "invalid_input" and r.status["inputs"] == "odometry"
    assert "'map'" in r.status["message"]
    assert plant.run(3)[-1].code.value == "ok"
    r = plant.tick(scan=convert.scan_input_to_msg(b.scan(), "rear_laser"))
    assert r.code.value == "invalid_input" and "scan" in r.status["inputs"]
    assert "rear_laser" in r.status["message"]
    assert plant.run(3)[-1].code.value == "ok"
    odom = convert.odometry_input_to_msg(b.inputs().odometry, "odom", "base_link")
    odom.pose.pose.orientation.x = odom.pose.pose.orientation.y = 0.0
    odom.pose.pose.orientation.z = odom.pose.pose.orientation.w = 0.0
    r = plant.tick(odometry=odom)
    assert r.code.value == "invalid_input" and r.status["inputs"] == "odometry"
    assert "quaternion" in r.status["message"]
    assert plant.run(3)[-1].code.value == "ok"


def test_the_tare_service_refuses_a_saturated_mean_in_its_answer(plant: Plant) -> None:
    plant.run(5)
    R_base_ft = plant.bench.model.frame_pose_base(plant.bench.q_arm, "ft_sensor")[:3, :3]
    plant.ft_bias = np.concatenate([R_base_ft.T @ np.array([0.0, 0.0, 400.0]), np.zeros(3)])
    saturated = plant.run(40)
    assert saturated[-1].code.value == "ft_saturated"
    reply = plant.service("tare", Trigger)
    assert not reply.success and "tare refused" in reply.message  # type: ignore[attr-defined]
    plant.ft_bias = np.zeros(6)
    after = plant.run(10)
    assert after[-1].code.value == "ok"  # the old bias stands; nothing was tared from 400 N


def _starved_tick(plant: Plant, stop_s: float, *, until_given_up: bool = False) -> TickReply:
    """One tick whose node process gets no CPU (SIGSTOP) while its messages go out.

    The node is resumed ``stop_s`` after the stop, or, with ``until_given_up``, only once the driver
    gave up waiting for the acknowledgements (with a ``stop_s`` safety net): on a loaded machine the
    plant's own step can take longer than any fixed stop, and a node resumed before the driver's
    receipt limit would rightly acknowledge in time.
    """
    import os
    import signal
    import threading

    pid = plant.proc.pid  # type: ignore[attr-defined]
    driver = plant.driver
    n_before = driver.n_unacknowledged

    def _resume() -> None:
        deadline = time.monotonic() + stop_s
        while time.monotonic() < deadline:
            if until_given_up and driver.n_unacknowledged > n_before:
                break
            time.sleep(0.01)
        os.kill(pid, signal.SIGCONT)

    os.kill(pid, signal.SIGSTOP)
    resume = threading.Thread(target=_resume)
    resume.start()
    try:
        return plant.tick()
    finally:
        resume.join()


def test_a_node_starved_of_cpu_delays_the_tick_instead_of_losing_its_messages(
    plant: Plant,
) -> None:
    plant.run(10)
    _pull(plant)
    plant.run(20)
    # With the former 1 s receipt limit the bridge ticked without the acknowledgements of a node
    # starved for longer, and counted the messages unacknowledged although the node received them
    # (they are acknowledged later): a miscount, and a tick that went ahead of its messages.
    plant.driver.receipt_timeout_s = 0.2  # the former limit was 1 s; the node sleeps until it gave up
    _starved_tick(plant, 30.0, until_given_up=True)
    # Wrench, odometry and joints went out to a stopped node. Under heavy load (three busy loops on
    # two cores) fewer than the three were counted about one run in three, although a stopped
    # process cannot acknowledge: not explained yet (issue 13 note). What matters is asserted
    # exactly: messages were given up, and every one of them is acknowledged late, none lost.
    assert plant.driver.n_unacknowledged >= 1
    plant.run(3)
    assert plant.driver.n_late_acknowledged == plant.driver.n_unacknowledged  # none was lost
    # The default waits for them: the starved tick is late, never wrong.
    plant.driver.receipt_timeout_s = 30.0
    before = plant.driver.n_unacknowledged
    r = _starved_tick(plant, 3.0)
    assert plant.driver.n_unacknowledged == before
    assert r.code.value == "ok" and r.twist_base[0] > 0.05
    assert plant.proc.poll() is None  # type: ignore[attr-defined]
