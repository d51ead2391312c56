"""The leader's gait (issue 14): minimum-jerk starts and stops, stops, reversals, hesitation, hands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from loadshare.errors import ParameterError
from loadshare.sim.gait import (
    ARC_STEP_M,
    STOP_DISTANCE_FACTOR,
    min_jerk_start,
    min_jerk_stop,
    min_jerk_transition,
    round_corners,
)
from loadshare.sim.human import LeaderHuman, LeaderSpec, parse_human

DT = 0.01
BOARD_WEIGHT_N = 2.0 * 9.81


def test_the_start_and_stop_are_the_halves_of_the_flash_hogan_minimum_jerk_bell() -> None:
    # the rest-to-rest minimum-jerk speed over τ ∈ [0, 1] is ∝ 30 τ²(1 − τ)², peak 1.875 at τ = 1/2
    def bell(tau: float) -> float:
        return 30.0 * tau**2 * (1.0 - tau) ** 2 / 1.875

    for sigma in np.linspace(0.0, 1.0, 11):
        assert min_jerk_start(sigma) == pytest.approx(bell(sigma / 2.0), abs=1e-12)
        assert min_jerk_stop(sigma) == pytest.approx(bell((1.0 + sigma) / 2.0), abs=1e-12)
    # zero acceleration at both ends (central finite differences)
    h = 1e-6
    for f in (min_jerk_start, min_jerk_stop):
        for sigma in (h, 1.0 - h):
            assert abs((f(sigma + h) - f(sigma - h)) / (2 * h)) < 1e-4
    # a stop from V over T covers (8/15) V T
    assert quad(min_jerk_stop, 0.0, 1.0)[0] == pytest.approx(STOP_DISTANCE_FACTOR, rel=1e-12)
    assert min_jerk_transition(0.0) == 0.0 and min_jerk_transition(1.0) == 1.0


def _walk(spec: LeaderSpec, seconds: float, rng: np.random.Generator | None = None) -> tuple[
    LeaderHuman, np.ndarray, np.ndarray
]:
    """Walk the leader with the board end following their hand exactly (a perfect robot)."""
    human = LeaderHuman(spec, BOARD_WEIGHT_N, rng)
    end = np.zeros(3)
    human.reset(end, np.array([1.0, 0.0, 0.0]))
    positions, speeds = [], []
    prev = human.update(0.0, DT, end, np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0)
    for k in range(1, round(seconds / DT)):
        hand = prev.hand_position_odom
        state = human.update(k * DT, DT, hand, np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0)
        positions.append(state.body_position_odom.copy())
        speeds.append(state.intent_speed_mps)
        prev = state
    return human, np.array(positions), np.array(speeds)


def test_a_leader_with_a_minimum_jerk_stop_arrives_at_the_last_waypoint_at_rest() -> None:
    spec = LeaderSpec(
        waypoints_m=((5.0, 0.0),), speed_mps=1.0, accel_time_s=1.0, stop_time_s=1.5
    )
    human, pos, speed = _walk(spec, 12.0)
    assert human.finished
    assert pos[-1, 0] == pytest.approx(5.0, abs=0.02)
    assert speed[-1] == 0.0
    assert speed.max() == pytest.approx(1.0, abs=1e-9)
    v = np.diff(pos[:, 0]) / DT
    assert np.abs(np.diff(v)).max() / DT < 2.5  # no speed step: a bounded acceleration [m/s²]


def test_stop_and_go_stops_at_each_waypoint_then_walks_back_along_the_line() -> None:
    spec = LeaderSpec(
        waypoints_m=((4.0, 0.0), (1.0, 0.0)),
        intent="stop_and_go",
        speed_mps=0.8,
        accel_time_s=0.5,
        stop_time_s=0.4,
        pause_s=1.0,
    )
    _, pos, speed = _walk(spec, 16.0)
    far = int(np.argmax(pos[:, 0]))
    assert pos[far, 0] == pytest.approx(4.0, abs=0.02)  # stopped at the turn point, not beyond
    assert pos[-1, 0] == pytest.approx(1.0, abs=0.02)
    stood = np.flatnonzero(speed[far:] == 0.0)
    assert stood.size * DT >= 1.0 - 1e-9  # the pause
    assert np.abs(pos[:, 1]).max() == 0.0


def test_reversing_walks_the_path_back_to_where_they_started() -> None:
    spec = LeaderSpec(waypoints_m=((3.0, 0.0),), intent="reversing", speed_mps=1.0, pause_s=0.5)
    human, pos, _ = _walk(spec, 10.0)
    start = 0.0 + spec.reach_m  # they stand reach_m beyond the board end at the start
    assert pos[:, 0].max() == pytest.approx(3.0, abs=1e-9)
    assert pos[-1, 0] == pytest.approx(start, abs=1e-9)
    assert human.finished


def test_a_hesitant_leader_slows_to_the_hesitation_speed_at_seeded_times() -> None:
    spec = LeaderSpec(
        waypoints_m=((60.0, 0.0),), intent="hesitant", speed_mps=1.0, hesitation_period_s=3.0
    )
    _, _, a = _walk(spec, 20.0, np.random.default_rng(4))
    _, _, b = _walk(spec, 20.0, np.random.default_rng(4))
    _, _, c = _walk(spec, 20.0, np.random.default_rng(5))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    walking = a[round(2.0 / DT) :]
    assert walking.min() == pytest.approx(spec.hesitation_factor, abs=1e-3)
    assert walking.max() == pytest.approx(1.0)


def test_hand_stiffness_and_damping_are_drawn_within_their_spread_and_only_when_asked() -> None:
    spec = LeaderSpec(waypoints_m=((5.0, 0.0),), stiffness_spread=0.2, damping_spread=0.3)
    ks, cs = [], []
    for seed in range(30):
        h = LeaderHuman(spec, BOARD_WEIGHT_N, np.random.default_rng(seed))
        ks.append(h.stiffness_npm)
        cs.append(h.damping_nspm)
        again = LeaderHuman(spec, BOARD_WEIGHT_N, np.random.default_rng(seed))
        assert again.stiffness_npm == h.stiffness_npm
    assert min(ks) >= 0.8 * 150.0 and max(ks) <= 1.2 * 150.0 and np.std(ks) > 5.0
    assert min(cs) >= 0.7 * 20.0 and max(cs) <= 1.3 * 20.0
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    plain = LeaderHuman(LeaderSpec(waypoints_m=((5.0, 0.0),)), BOARD_WEIGHT_N, rng)
    assert plain.stiffness_npm == 150.0 and rng.bit_generator.state == state  # nothing drawn


def _path_length(start: tuple[float, float], pts: np.ndarray) -> float:
    full = np.vstack([start, pts])
    return float(np.hypot(*np.diff(full, axis=0).T).sum())


def test_a_rounded_corner_is_the_tangent_arc_of_the_turn_radius() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        theta = float(rng.uniform(0.2, 2.0))  # the turn angle
        sign = float(rng.choice([-1.0, 1.0]))
        r = float(rng.uniform(0.2, 0.8))
        corner = np.array([4.0, 0.0])
        after = corner + 3.0 * np.array([math.cos(sign * theta), math.sin(sign * theta)])
        pts, stops = round_corners((0.0, 0.0), np.array([corner, after]), [1], r)
        assert stops == [len(pts) - 1] and np.array_equal(pts[-1], after)
        arc = pts[:-1]
        tangent = r * math.tan(theta / 2.0)
        assert tangent < 1.5  # shorter than half of either leg: nothing cuts this arc
        # it starts and ends a tangent length from the corner, on the legs
        assert np.allclose(arc[0], corner - [tangent, 0.0], atol=1e-12)
        assert np.allclose(arc[-1], corner + tangent * (after - corner) / 3.0, atol=1e-12)
        # every point is r from the centre, which lies r to the side of the first leg
        centre = corner - [tangent, 0.0] + [0.0, sign * r]
        assert np.allclose(np.hypot(*(arc - centre).T), r, atol=1e-12)
        # chords no longer than ARC_STEP_M, turning by equal steps that add up to θ
        chords = np.diff(np.vstack([[0.0, 0.0], pts]), axis=0)
        heading = np.unwrap(np.arctan2(chords[:, 1], chords[:, 0]))
        assert np.hypot(*np.diff(arc, axis=0).T).max() <= ARC_STEP_M + 1e-12
        assert heading[-1] - heading[0] == pytest.approx(sign * theta, abs=1e-12)
        assert np.abs(np.diff(heading)).max() <= ARC_STEP_M / r + 1e-9
        # the walked length: both legs less two tangents, plus the arc, r·θ (chords: just short)
        exact = 4.0 + 3.0 - 2.0 * tangent + r * theta
        assert exact - 1e-3 < _path_length((0.0, 0.0), pts) <= exact + 1e-12


def test_corner_rounding_keeps_stops_shrinks_on_short_legs_and_is_off_at_zero() -> None:
    square = np.array([[2.0, 0.0], [2.0, 0.3], [0.0, 0.3]])
    same, stops = round_corners((0.0, 0.0), square, [2], 0.0)
    assert np.array_equal(same, square) and stops == [2]
    # a stop keeps its sharp corner and its index points at it
    pts, stops = round_corners((0.0, 0.0), square, [0, 1, 2], 0.5)
    assert np.array_equal(pts, square) and stops == [0, 1, 2]
    # legs of 2 and 0.3 m: the arcs at both right-angle corners are cut to half of the short leg
    pts, stops = round_corners((0.0, 0.0), square, [2], 0.5)
    assert np.array_equal(pts[stops[0]], square[2])
    assert np.allclose(pts[0], [2.0 - 0.15, 0.0]) and np.any(np.all(np.isclose(pts, [2.0, 0.15]), 1))
    r_cut = 0.15  # tan(π/4) = 1
    exact = 2.0 + 0.3 + 2.0 - 4 * 0.15 + 2 * r_cut * math.pi / 2
    assert exact - 1e-3 < _path_length((0.0, 0.0), pts) <= exact + 1e-12


def test_a_leader_turning_on_an_arc_has_no_velocity_step_and_no_force_step() -> None:
    def corner_walk(radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        spec = LeaderSpec(
            waypoints_m=((4.0, 0.0), (4.0, 4.0)), speed_mps=0.8, accel_time_s=1.0,
            stop_time_s=1.0, lag_threshold_m=5.0, force_limit_n=100.0, turn_radius_m=radius_m,
        )
        human = LeaderHuman(spec, BOARD_WEIGHT_N)
        end, axis = np.zeros(3), np.array([1.0, 0.0, 0.0])
        human.reset(end, axis)
        # the board end is a pure damper pulled by the hand, as a following robot would be
        v_end = np.zeros(3)
        forces, bodies = [], []
        for k in range(round(20.0 / DT)):
            state = human.update(k * DT, DT, end, v_end, axis, 0.0)
            forces.append(state.effort_force_odom[:2])
            bodies.append(state.body_position_odom)
            v_end = state.effort_force_odom / 60.0  # a damper of 60 N·s/m
            end = end + DT * v_end
        return np.array(forces), np.array(bodies)

    jumps, steps = {}, {}
    for radius_m in (0.0, 0.6):
        forces, bodies = corner_walk(radius_m)
        assert bodies[-1] == pytest.approx([4.0, 4.0], abs=0.02)  # they still end at the last point
        velocity = np.diff(bodies, axis=0) / DT
        jumps[radius_m] = np.hypot(*np.diff(velocity, axis=0).T).max()
        near = np.hypot(*(bodies[1:] - [4.0, 0.0]).T) < 1.0  # within 1 m of the corner
        steps[radius_m] = np.hypot(*np.diff(forces, axis=0).T)[near].max()
    # sharp: the body velocity turns by 90° within the one or two periods that hold the corner
    assert jumps[0.0] > 0.4
    # on the arc, at most the chord angle ARC_STEP_M / r of the speed, plus the gait's own change
    # of speed in one period (a minimum-jerk start of 1 s peaks at 1.5 V/s)
    assert jumps[0.6] <= 0.8 * ARC_STEP_M / 0.6 + 1.5 * 0.8 * DT + 1e-9
    # the hand's damper (c = 20 N·s/m) turns the sharp corner's velocity jump into a force step
    assert steps[0.0] > 5.0
    assert steps[0.6] < 0.1 * steps[0.0]


def test_bad_gait_keys_are_rejected_with_the_key_named() -> None:
    with pytest.raises(ParameterError) as exc:
        parse_human({"model": "leader", "waypoints_m": [[1, 0]], "intent": "wander"})
    assert exc.value.field == "human.intent"
    with pytest.raises(ParameterError) as exc:
        parse_human({"model": "leader", "waypoints_m": [[1, 0]], "stiffness_spread": 1.5})
    assert exc.value.field == "human.stiffness_spread"
    with pytest.raises(ParameterError) as exc:
        parse_human({"model": "leader", "waypoints_m": [[1, 0]], "turn_radius_m": -0.5})
    assert exc.value.field == "human.turn_radius_m"
    spec = parse_human({"model": "leader", "waypoints_m": [[1, 0]], "stop_time_s": 0.5})
    assert isinstance(spec, LeaderSpec) and math.isclose(spec.stop_time_s, 0.5)
