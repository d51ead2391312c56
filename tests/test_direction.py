"""Direction proposal: free side of a face, hysteresis under a noisy pull, dead ends, closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.admittance import TwoMassAdmittance
from loadshare.obstacles.direction import DirectionProposal, free_lane_shifts
from loadshare.obstacles.field import ObstacleField
from loadshare.params import AdmittanceParams, FieldParams

HALF = (0.48, 0.40)


def segment(p0: tuple[float, float], p1: tuple[float, float], step: float = 0.05) -> np.ndarray:
    n = max(2, math.ceil(math.dist(p0, p1) / step) + 1)
    return np.column_stack([np.linspace(p0[0], p1[0], n), np.linspace(p0[1], p1[1], n)])


def pull(angle_rad: float = 0.0, magnitude_n: float = 10.0) -> np.ndarray:
    return np.array([magnitude_n * math.cos(angle_rad), magnitude_n * math.sin(angle_rad), 0.0, 0.0, 0.0, 0.0])


def run_static(points: np.ndarray, steps: int = 100, angles: np.ndarray | None = None,
               params: FieldParams | None = None) -> list:
    dp = DirectionProposal(params or FieldParams(), HALF)
    angles = np.zeros(steps) if angles is None else angles
    return [dp.update(np.zeros(3), pull(a), points, 0.01) for a in angles]


# ------------------------------------------------------------------------------------------ lanes
def test_free_lane_shifts_need_the_footprint_plus_a_margin_on_each_side() -> None:
    # One obstacle point straight ahead at b = 0: the box [b_min, b_max] = [−0.4, 0.4] touches it for
    # shifts t in (−0.4, 0.4); with a 0.05 margin the nearest lanes are at ±0.45.
    b = np.array([0.0])
    t_left, t_right = free_lane_shifts(b - 0.4, b + 0.4, -3.0, 3.0, 0.05)
    assert t_left == pytest.approx(0.45) and t_right == pytest.approx(0.45)
    # Two points 0.89 m apart leave a stretch of 0.09 m of shifts between them: a lane for a margin of
    # 0.04, none for 0.05 (then the robot must go around one of them).
    b = np.array([-0.445, 0.445])
    assert free_lane_shifts(b - 0.4, b + 0.4, -3.0, 3.0, 0.04) == (0.0, 0.0)
    t_left, t_right = free_lane_shifts(b - 0.4, b + 0.4, -3.0, 3.0, 0.05)
    assert t_left == pytest.approx(0.895) and t_right == pytest.approx(0.895)
    # Room to slide is limited by what stands beside the robot.
    assert free_lane_shifts(np.array([-0.4]), np.array([0.4]), -3.0, 0.3, 0.05) == (math.inf, pytest.approx(0.45))


# ------------------------------------------------------------------------------------------ choice
@pytest.mark.parametrize("mirror", [1.0, -1.0])
def test_picks_the_nearer_free_end_of_a_finite_wall(mirror: float) -> None:
    # A wall across the pull 0.12 m ahead of the front, from y = −2.2 to y = +0.9 (mirrored: −0.9..2.2).
    wall = segment((0.60, -2.2 * mirror), (0.60, 0.9 * mirror))
    res = run_static(wall)
    last = res[-1]
    assert last.engaged and not last.blocked
    assert last.side == int(mirror)
    near, far = (last.shift_left_m, last.shift_right_m) if mirror > 0 else (last.shift_right_m, last.shift_left_m)
    assert near == pytest.approx(0.9 + 0.40 + FieldParams().gap_margin_m, abs=0.011)
    assert far > near
    # the tangential force points to the chosen side (base y), not along the pull
    assert np.sign(last.wrench_tangential[1]) == mirror and abs(last.wrench_tangential[0]) < 1e-9


def test_the_choice_holds_under_ten_degree_noise_in_the_pull() -> None:
    rng = np.random.default_rng(3)
    # Free ends 0.9 m (left) and 1.2 m (right) beyond the footprint's sides: the nearer is the left.
    wall = segment((0.60, -1.6), (0.60, 1.3))
    angles = rng.uniform(-math.radians(10.0), math.radians(10.0), 600)
    res = run_static(wall, angles=angles)
    sides = np.array([r.side for r in res])
    first = int(np.argmax(sides != 0))
    assert sides[first] == 1
    assert np.all(sides[first:] == 1)
    assert not any(r.blocked for r in res)


def test_switches_side_only_when_the_other_becomes_clearly_nearer() -> None:
    p = FieldParams()
    dp = DirectionProposal(p, HALF)
    left_end = 1.0
    for _ in range(50):
        r = dp.update(np.zeros(3), pull(), segment((0.60, -1.2), (0.60, left_end)), 0.01)
    assert r.side == 1
    # The left end moves out to 1.3 m: the right one (1.2 m) is nearer, but by less than the margin.
    for _ in range(50):
        r = dp.update(np.zeros(3), pull(), segment((0.60, -1.2), (0.60, 1.3)), 0.01)
    assert r.side == 1
    # Far out to 2.5 m: now the right side is nearer by more than switch_margin_m.
    for _ in range(50):
        r = dp.update(np.zeros(3), pull(), segment((0.60, -1.2), (0.60, 2.5)), 0.01)
    assert r.side == -1


def test_reports_blocked_in_a_dead_end_and_proposes_nothing() -> None:
    u = np.vstack([segment((-1.0, 0.6), (0.6, 0.6)), segment((-1.0, -0.6), (0.6, -0.6)),
                   segment((0.6, -0.6), (0.6, 0.6))])
    res = run_static(u, steps=120)
    assert res[-1].blocked and res[-1].side == 0
    assert math.isinf(res[-1].shift_left_m) and math.isinf(res[-1].shift_right_m)
    assert np.all(res[-1].wrench_tangential == 0.0)
    # not reported at once: confirmed after blocked_confirm_s
    confirm = FieldParams().blocked_confirm_s
    first = next(i for i, r in enumerate(res) if r.blocked)
    assert first * 0.01 == pytest.approx(confirm, abs=0.021)


def test_an_oblique_wall_is_left_to_the_field() -> None:
    # 45° to the pull, 0.12 m ahead at its nearest point in the lane: the field's own gradient has a
    # component along the wall, so it slides the robot by itself.
    wall = segment((0.0, -1.0), (2.0, 1.0))
    wall = wall[wall[:, 0] > 0.55]
    res = run_static(wall)
    assert not res[-1].engaged and res[-1].side == 0
    assert res[-1].face_angle_rad == pytest.approx(math.pi / 4, abs=0.05)


def test_nothing_is_proposed_without_a_pull_or_when_the_lane_ahead_is_free() -> None:
    wall = segment((0.60, -2.2), (0.60, 0.9))
    dp = DirectionProposal(FieldParams(), HALF)
    for _ in range(50):
        r = dp.update(np.zeros(3), pull(magnitude_n=1.0), wall, 0.01)
    assert not r.engaged and np.all(r.wrench_tangential == 0.0)
    # a passage 0.90 m wide straight ahead is a lane (0.05 m each side > gap_margin_m)
    corridor = np.vstack([segment((0.7, 0.45), (3.0, 0.45)), segment((0.7, -0.45), (3.0, -0.45))])
    res = run_static(corridor)
    assert not res[-1].engaged and res[-1].shift_left_m == 0.0


def test_does_not_engage_while_the_base_still_moves_along_the_pull() -> None:
    wall = segment((0.60, -2.2), (0.60, 0.9))
    dp = DirectionProposal(FieldParams(), HALF)
    pose = np.zeros(3)
    for _ in range(50):  # moving at 0.3 m/s toward the wall, the wall moving along (same geometry)
        pose = pose + np.array([0.003, 0.0, 0.0])
        r = dp.update(pose, pull(), wall + pose[:2], 0.01)
    assert not r.engaged
    for _ in range(100):  # stopped: the filtered speed falls below stall_speed_mps within 0.6 s
        r = dp.update(pose, pull(), wall + pose[:2], 0.01)
    assert r.engaged and r.side == 1


# ------------------------------------------------------------------------------------------ closed loop
def run_pull(points: np.ndarray, duration_s: float) -> dict[str, np.ndarray]:
    """Admittance (6.3)–(6.4), kinematic base, field + proposal on fixed points; 8 N along odom x."""
    p = FieldParams()
    adm = TwoMassAdmittance(AdmittanceParams())
    fld, dp = ObstacleField(p, HALF), DirectionProposal(p, HALF)
    pose = np.zeros(3)
    dt = 0.01
    log = {"pose": [], "speed": [], "blocked": [], "side": []}
    for k in range(round(duration_s / dt)):
        if k % 4 == 0:
            fld.update(points, pose)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        wext = np.array([8.0 * c, -8.0 * s, 0.0, 0.0, 0.0, 0.0])
        d = dp.update(pose, wext, points, dt)
        twist = adm.step(wext, fld.query(pose, dt).wrench_obs + d.wrench_tangential, dt).twist_base_des
        pose = pose + dt * np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]])
        log["pose"].append(pose.copy())
        log["speed"].append(math.hypot(twist[0], twist[1]))
        log["blocked"].append(d.blocked)
        log["side"].append(d.side)
    return {k: np.array(v) for k, v in log.items()}


def test_closed_loop_a_pull_into_a_finite_wall_slides_to_its_free_end_and_past_it() -> None:
    wall = np.vstack([segment((3.0, -2.0), (3.0, 0.6)), segment((3.1, -2.0), (3.1, 0.6))])
    run = run_pull(wall, 20.0)
    pose = run["pose"]
    assert pose[-1, 0] > 4.0 and pose[-1, 1] > 0.6  # around the left end and past the wall
    assert set(np.unique(run["side"])) <= {0, 1}  # never proposed the far side
    assert not run["blocked"].any()


def test_closed_loop_a_dead_end_stops_the_robot_reports_blocked_and_does_not_oscillate() -> None:
    u = np.vstack([segment((1.0, 0.6), (4.0, 0.6)), segment((1.0, -0.6), (4.0, -0.6)),
                   segment((4.0, -0.6), (4.0, 0.6))])
    run = run_pull(u, 20.0)
    last = slice(-300, None)  # the last 3 s
    assert run["blocked"][last].all()
    assert run["speed"][last].max() < 0.01
    assert np.ptp(run["pose"][last, 1]) < 0.005 and np.ptp(run["pose"][last, 0]) < 0.005
    assert run["pose"][-1, 0] + 0.48 < 4.0  # stopped short of the end wall
