"""Human partner models: force profile windows and frames, the leader's walking and hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.sim.human import ForceProfileHuman, ForceSegment, LeaderHuman, parse_human

BOARD_WEIGHT_N = 2.0 * 9.81


def test_step_pulse_and_ramp_segments_follow_their_time_windows() -> None:
    step = ForceSegment(kind="step", start_s=1.0)
    pulse = ForceSegment(kind="pulse", start_s=1.0, duration_s=0.5)
    ramp = ForceSegment(kind="ramp", start_s=1.0, duration_s=2.0, hold_s=1.0)
    assert [step.factor(t) for t in (0.99, 1.0, 100.0)] == [0.0, 1.0, 1.0]
    assert [pulse.factor(t) for t in (0.99, 1.0, 1.49, 1.5)] == [0.0, 1.0, 1.0, 0.0]
    assert [ramp.factor(t) for t in (1.0, 1.5, 2.0, 3.0, 3.99, 4.0)] == pytest.approx(
        [0, 0.25, 0.5, 1, 1, 0]
    )


def test_segments_add_up() -> None:
    spec = parse_human(
        {
            "model": "force_profile",
            "segments": [
                {"kind": "step", "start_s": 0.0, "force_n": [1, 0, 0]},
                {
                    "kind": "pulse",
                    "start_s": 1.0,
                    "duration_s": 1.0,
                    "force_n": [2, 3, 0],
                    "torque_nm": [0, 0, 4],
                },
            ],
        }
    )
    human = ForceProfileHuman(spec, BOARD_WEIGHT_N)  # type: ignore[arg-type]
    end = np.array([2.0, 0.0, 0.8])
    s = human.update(1.5, 0.01, end, np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0)
    assert s.effort_force_odom == pytest.approx([3.0, 3.0, 0.0])
    assert s.torque_odom == pytest.approx([0.0, 0.0, 4.0])


def test_a_robot_frame_profile_rotates_with_the_base_and_a_world_frame_one_does_not() -> None:
    seg = [{"kind": "step", "start_s": 0.0, "force_n": [5, 0, 0], "torque_nm": [1, 0, 0]}]
    robot = ForceProfileHuman(
        parse_human({"model": "force_profile", "frame": "robot", "segments": seg}),  # type: ignore[arg-type]
        BOARD_WEIGHT_N,
    )
    world = ForceProfileHuman(
        parse_human({"model": "force_profile", "frame": "world", "segments": seg}),  # type: ignore[arg-type]
        BOARD_WEIGHT_N,
    )
    args = (
        1.0,
        0.01,
        np.array([0.0, 2.0, 0.8]),
        np.zeros(3),
        np.array([0.0, 1.0, 0.0]),
        math.pi / 2,
    )
    r, w = robot.update(*args), world.update(*args)
    assert r.effort_force_odom == pytest.approx([0.0, 5.0, 0.0], abs=1e-12)
    assert r.torque_odom == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    assert w.effort_force_odom == pytest.approx([5.0, 0.0, 0.0])


def test_both_models_carry_their_share_of_the_board_weight() -> None:
    fp = ForceProfileHuman(
        parse_human(
            {
                "model": "force_profile",
                "weight_share": 0.5,  # type: ignore[arg-type]
                "segments": [{"kind": "step", "start_s": 5.0, "force_n": [9, 0, 0]}],
            }
        ),
        BOARD_WEIGHT_N,
    )
    leader = LeaderHuman(parse_human({"model": "leader", "waypoints_m": [[5, 0]]}), BOARD_WEIGHT_N)  # type: ignore[arg-type]
    end, axis = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0])
    leader.reset(end, axis)
    for h in (fp, leader):
        s = h.update(0.0, 0.01, end, np.zeros(3), axis, 0.0)
        assert s.force_odom == pytest.approx([0.0, 0.0, 0.5 * BOARD_WEIGHT_N])
        assert s.effort_force_odom == pytest.approx([0.0, 0.0, 0.0])


def test_the_body_stands_beyond_the_hand_along_the_board() -> None:
    spec = parse_human(
        {
            "model": "force_profile",
            "stand_off_m": 0.4,
            "side_offset_m": 0.3,
            "segments": [{"kind": "step", "start_s": 0.0}],
        }
    )
    s = ForceProfileHuman(spec, BOARD_WEIGHT_N).update(  # type: ignore[arg-type]
        0.0, 0.01, np.array([1.0, 1.0, 0.8]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.0
    )
    assert s.body_position_odom == pytest.approx([1.0 - 0.3, 1.4])
    assert s.body_yaw_rad == pytest.approx(math.pi / 2)


def _leader(**over: object) -> LeaderHuman:
    data = {
        "model": "leader",
        "waypoints_m": [[20.0, 0.0]],
        "speed_mps": 0.4,
        "stiffness_npm": 100.0,
        "damping_nspm": 0.0,
        "force_limit_n": 500.0,
        "lag_threshold_m": 0.25,
        "reach_m": 0.3,
        "start_delay_s": 0.5,
    }
    data.update(over)
    return LeaderHuman(parse_human(data), BOARD_WEIGHT_N)  # type: ignore[arg-type]


def test_a_leader_waits_for_the_delay_then_walks_at_the_speed_of_the_slow_down_law() -> None:
    human = _leader()
    end, axis = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0])
    human.reset(end, axis)
    dt = 0.01
    xs = []
    for k in range(200):
        s = human.update(k * dt, dt, end, np.zeros(3), axis, 0.0)
        xs.append(s.body_position_odom[0])
        end = np.array(
            [s.body_position_odom[0] - 0.3, 0.0, 0.8]
        )  # the board end reaches the hand's rest point
    assert xs[49] == pytest.approx(2.3)  # still standing at t = 0.49 s
    # The board end lags one period behind, so the stretch is v·dt and v = v_pref (1 − v·dt / lag):
    v_pref, lag = 0.4, 0.25
    expected = v_pref / (1.0 + v_pref * dt / lag)
    speed = (xs[-1] - xs[100]) / (99 * dt)
    assert speed == pytest.approx(expected, rel=1e-9)


def test_a_leader_stops_when_the_stretch_reaches_the_lag_threshold_and_pulls_with_the_spring() -> (
    None
):
    human = _leader(start_delay_s=0.0)
    end, axis = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0])
    human.reset(end, axis)
    s = None
    for k in range(3000):  # the robot does not move at all
        s = human.update(k * 0.01, 0.01, end, np.zeros(3), axis, 0.0)
    assert s is not None
    stretch = s.body_position_odom[0] - 0.3 - end[0]
    assert stretch == pytest.approx(0.25, abs=1e-3)
    assert s.effort_force_odom[0] == pytest.approx(100.0 * stretch)


def test_a_leader_hand_force_is_limited() -> None:
    human = _leader(start_delay_s=0.0, force_limit_n=10.0, stiffness_npm=1000.0)
    end, axis = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0])
    human.reset(end, axis)
    s = None
    for k in range(300):
        s = human.update(k * 0.01, 0.01, end, np.zeros(3), axis, 0.0)
    assert s is not None
    assert np.linalg.norm(s.effort_force_odom) == pytest.approx(10.0)


def test_a_leader_walks_the_waypoints_in_order_and_stops_at_the_last() -> None:
    human = _leader(waypoints_m=[[3.0, 0.0], [3.0, 1.0]], start_delay_s=0.0)
    end, axis = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0])
    human.reset(end, axis)
    path = []
    for k in range(1000):
        s = human.update(k * 0.01, 0.01, end, np.zeros(3), axis, 0.0)
        path.append(s.body_position_odom.copy())
        u = s.body_position_odom - end[:2]
        end = np.array([*(s.body_position_odom - 0.3 * u / np.linalg.norm(u)), 0.8])
    assert human.finished
    assert path[-1] == pytest.approx([3.0, 1.0])
    assert max(p[0] for p in path) <= 3.0 + 1e-12


def test_hand_damping_resists_a_velocity_step_and_fades_as_the_hand_follows() -> None:
    c, f_hz, dt = 20.0, 0.5, 0.01
    spec = parse_human(
        {
            "model": "force_profile",
            "hand_damping_nspm": c,
            "hand_follow_hz": f_hz,
            "segments": [{"kind": "step", "start_s": 0.0, "force_n": [3, 0, 0]}],
        }
    )
    human = ForceProfileHuman(spec, BOARD_WEIGHT_N)  # type: ignore[arg-type]
    end, axis, v = np.array([2.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])
    forces = [human.update(k * dt, dt, end, v, axis, 0.0).effort_force_odom[0] for k in range(400)]
    alpha = 1.0 - math.exp(-2.0 * math.pi * f_hz * dt)
    expected = [3.0 - c * 0.2 * (1.0 - alpha) ** k for k in range(400)]
    assert forces == pytest.approx(expected, abs=1e-12)
    assert forces[-1] == pytest.approx(3.0, abs=1e-3)  # steady motion is not braked
