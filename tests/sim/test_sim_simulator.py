"""The simulated robot driven by hand-made commands: F/T readings, servos, limits, contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.kinematics import RobotModel
from loadshare.params import LimitsParams, RobotParams, WrenchParams
from loadshare.sim.scenario import parse_scenario
from loadshare.sim.simulator import ContactReport, Simulator

HOLD = {"model": "force_profile", "segments": [{"kind": "step", "start_s": 100.0}]}
ROBOT = RobotModel()
Q0 = ROBOT.nominal_arm_configuration()


def _sim(
    *,
    human: dict[str, object] | None = None,
    obstacles: list[dict[str, object]] | None = None,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    sensors: dict[str, object] | None = None,
) -> Simulator:
    sc = parse_scenario(
        {
            "description": "test",
            "duration_s": 5.0,
            "human": human or HOLD,
            "robot": {"start_pose": list(start)},
            "world": {"obstacles": obstacles or []},
            "sensors": sensors or {},
        }
    )
    return Simulator(
        sc,
        RobotParams(),
        LimitsParams(),
        arm_configuration_rad=Q0,
        control_dt_s=0.01,
        rng=np.random.default_rng(seed),
    )


def _run(sim: Simulator, twist_base: tuple[float, float, float], n: int) -> list[ContactReport]:
    reports = []
    for _ in range(n):
        sim.inputs()
        sim.set_commands(np.asarray(twist_base, dtype=float), Q0, np.zeros(6))
        reports.append(sim.step())
    return reports


def test_the_ft_sensor_reads_the_applied_human_wrench_in_sensor_axes_within_noise() -> None:
    force, couple = np.array([12.0, -6.0, 4.0]), np.array([0.3, -0.5, 1.0])
    sim = _sim(
        human={
            "model": "force_profile",
            "frame": "world",
            "weight_share": 0.5,
            "segments": [
                {
                    "kind": "step",
                    "start_s": 0.0,
                    "force_n": force.tolist(),
                    "torque_nm": couple.tolist(),
                }
            ],
        },
        start=(0.5, -0.2, 0.4),
    )
    _run(sim, (0.0, 0.0, 0.0), 50)
    samples, qs = [], []
    for _ in range(100):
        inputs = sim.inputs()
        samples.append(inputs.wrench.wrench_ft)
        qs.append(np.concatenate([inputs.odometry.pose_odom, inputs.joints.positions_rad]))
        sim.set_commands(np.zeros(3), Q0, np.zeros(6))
        sim.step()
    # Independent reference: Pinocchio frames of the measured configuration, the gripper mass model
    # of the wrench pipeline, the board of RobotParams, the human wrench plus their weight support.
    q = np.mean(qs, axis=0)
    T_ft = ROBOT.frame_pose_odom(q, "ft_sensor")
    T_grasp = ROBOT.frame_pose_odom(q, "grasp")
    T_end = ROBOT.frame_pose_odom(q, "board_end")
    wp, rp, g = WrenchParams(), RobotParams(), 9.81
    support = np.array([0.0, 0.0, 0.5 * rp.board_mass_kg * g])
    loads = [
        (T_end[:3, 3], force + support),
        (
            T_ft[:3, :3] @ np.asarray(wp.payload_com_m) + T_ft[:3, 3],
            np.array([0, 0, -wp.payload_mass_kg * g]),
        ),
        (
            T_grasp[:3, :3] @ np.array([rp.board_length_m / 2, 0, 0]) + T_grasp[:3, 3],
            np.array([0, 0, -rp.board_mass_kg * g]),
        ),
    ]
    f_total = sum(f for _, f in loads)
    m_total = couple + sum(np.cross(p - T_ft[:3, 3], f) for p, f in loads)
    expected = np.concatenate([T_ft[:3, :3].T @ f_total, T_ft[:3, :3].T @ m_total])
    w = np.array(samples)
    sigma = np.array([0.1, 0.1, 0.1, 0.05, 0.05, 0.03])
    assert np.all(np.abs(w.mean(axis=0) - expected) < 5 * sigma / math.sqrt(len(w)) + 1e-3)
    assert w.std(axis=0) == pytest.approx(sigma, rel=0.25)
    assert (
        np.abs(sim.base_pose_odom() - (0.5, -0.2, 0.4)).max() < 3e-3
    )  # held still (servo stiffness)
    assert np.abs(sim.base_twist_base()).max() < 1e-4


def test_base_commands_arrive_in_base_link_and_obey_the_ridgeback_limits() -> None:
    sim = _sim(start=(0.0, 0.0, math.pi / 2))
    twists = []
    for _ in range(150):
        _run(sim, (3.0, 0.0, 0.0), 1)
        twists.append(sim.base_twist_base())
    tw = np.array(twists)
    speed = np.hypot(tw[:, 0], tw[:, 1])
    assert speed.max() <= 1.1 * 1.01
    assert speed[-1] == pytest.approx(1.1, rel=0.01)
    accel = np.diff(speed) / 0.01
    assert accel.max() <= 2.5 * 1.15
    x, y, yaw = sim.base_pose_odom()
    assert abs(x) < 0.01 and y > 0.8  # forward in base_link is +y in odom
    assert yaw == pytest.approx(math.pi / 2, abs=1e-3)
    # The odometry message: pose in odom, twist in base_link (as the Ridgeback driver publishes).
    odom = sim.inputs().odometry
    assert odom.pose_odom[1] == pytest.approx(y, abs=0.03)
    assert odom.twist_base == pytest.approx([1.1, 0.0, 0.0], abs=0.01)


def test_the_yaw_rate_and_yaw_acceleration_are_limited() -> None:
    sim = _sim()
    rates = []
    for _ in range(300):
        _run(sim, (0.0, 0.0, -5.0), 1)
        rates.append(sim.base_twist_base()[2])
    w = np.array(rates)
    assert w.min() == pytest.approx(-2.0, rel=0.01)
    assert np.abs(np.diff(w) / 0.01).max() <= 1.0 * 1.15


def test_the_base_holds_its_pose_at_zero_command_when_pushed() -> None:
    sim = _sim(
        human={
            "model": "force_profile",
            "frame": "robot",
            "segments": [{"kind": "step", "start_s": 0.0, "force_n": [20.0, 10.0, 0.0]}],
        }
    )
    _run(sim, (0.0, 0.0, 0.0), 300)
    # The push (20 N, 10 N at 1.9 m) only deflects the position-holding servos, by < 2 mm / mrad.
    assert np.abs(sim.base_pose_odom()).max() < 2e-3
    assert np.abs(sim.base_twist_base()).max() < 1e-4


def test_driving_into_a_wall_is_reported_as_contact_and_the_wall_stops_the_robot() -> None:
    wall_x = 1.2
    sim = _sim(
        obstacles=[
            {
                "name": "wall",
                "shape": "wall",
                "from_m": [wall_x + 0.05, -2.0],
                "to_m": [wall_x + 0.05, 2.0],
                "height_m": 0.5,
            }
        ]
    )
    reports = _run(sim, (0.4, 0.0, 0.0), 400)
    assert sum(r.onsets for r in reports) >= 1
    assert max(r.max_count for r in reports) >= 1
    pairs = set().union(*(r.pairs for r in reports))
    assert "base_link|wall" in pairs
    base_clearance, _ = sim.clearances_m()
    assert base_clearance < 0.005
    assert (
        sim.base_pose_odom()[0] + 0.48 < wall_x + 0.02
    )  # pushes against it, does not pass through


def test_a_far_obstacle_gives_the_exact_clearance_and_no_contact() -> None:
    sim = _sim(
        obstacles=[
            {"shape": "cylinder", "position_m": [0.0, 2.0], "radius_m": 0.3, "height_m": 1.0}
        ]
    )
    reports = _run(sim, (0.0, 0.0, 0.0), 10)
    base, board = sim.clearances_m()
    assert base == pytest.approx(2.0 - 0.3 - 0.793 / 2, abs=1e-4)
    board_end = sim.body_pose("board_end")[0]
    assert board > 1.0 and board < np.hypot(board_end[0], board_end[1] - 2.0)
    assert all(r.max_count == 0 for r in reports)


def test_a_moving_obstacle_translates_at_its_constant_velocity() -> None:
    sim = _sim(
        obstacles=[
            {
                "name": "cart",
                "shape": "box",
                "position_m": [3.0, -2.0],
                "size_m": [0.5, 0.5, 0.5],
                "velocity_mps": [0.0, 0.5],
            }
        ]
    )
    _run(sim, (0.0, 0.0, 0.0), 100)
    gid = int(sim.obstacles.geom_ids[0])
    assert sim.data.geom_xpos[gid][:2] == pytest.approx([3.0, -2.0 + 0.5 * sim.t_s], abs=1e-9)
    assert sim.obstacles.positions_m(sim.t_s)[0] == pytest.approx([3.0, -2.0 + 0.5 * sim.t_s, 0.25])


def test_the_arm_tracks_streamed_joint_targets() -> None:
    sim = _sim()
    qd = np.array([0.2, -0.1, 0.15, 0.3, -0.2, 0.5])
    errors = []
    for k in range(100):
        sim.inputs()
        target = Q0 + qd * (k + 1) * 0.01
        sim.set_commands(np.zeros(3), target, qd)
        sim.step()
        errors.append(np.abs(sim.arm_state()[0] - target).max())
    assert max(errors[20:]) < 2e-3
    assert sim.arm_state()[1] == pytest.approx(qd, abs=5e-3)


def test_the_simulation_is_deterministic_for_a_seed() -> None:
    def stream(seed: int) -> np.ndarray:
        sim = _sim(
            seed=seed,
            obstacles=[{"shape": "box", "position_m": [2.0, 1.0], "size_m": [0.4, 0.4, 1.0]}],
        )
        out = []
        for _ in range(30):
            inputs = sim.inputs()
            out.append(np.concatenate([inputs.wrench.wrench_ft, inputs.odometry.pose_odom]))
            if inputs.scan is not None:
                out.append(np.nan_to_num(inputs.scan.ranges_m, posinf=99.0)[:6])
            sim.set_commands(np.array([0.2, 0.1, 0.3]), Q0, np.zeros(6))
            sim.step()
        return np.concatenate(out)

    a, b, c = stream(1), stream(1), stream(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
