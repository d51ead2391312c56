"""The safety filter on synthetic scans: closed loops with a kinematic base, and its building blocks."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from loadshare.errors import InputError
from loadshare.footprint import rectangle_signed_distance
from loadshare.io_types import StatusCode
from loadshare.params import LimitsParams, SafetyParams
from loadshare.safety.backup import backup_clearance, backup_poses, brake_once
from loadshare.safety.bounds import braking_speed, stopping_distance
from loadshare.safety.filter import SafetyFilter
from loadshare.safety.qp import project_onto_polyhedron
from loadshare.synthetic import Box2D, cast_rays_2d

HALF = (0.48, 0.40)
LASER_XY = np.array([0.393, 0.0])
DT = 0.01
LIMITS = LimitsParams()


def scan_points(pose: np.ndarray, boxes: list[Box2D], beams: int = 1081) -> np.ndarray:
    """Hits of a 270° front LIDAR at ``pose`` in base_link coordinates (exact ray casting)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    origin = pose[:2] + np.array([[c, -s], [s, c]]) @ LASER_XY
    angles = np.deg2rad(-135.0) + np.arange(beams) * np.deg2rad(270.0) / (beams - 1)
    r = cast_rays_2d(origin, pose[2] + angles, boxes, 10.0)
    hit = np.isfinite(r)
    return LASER_XY + np.column_stack([r[hit] * np.cos(angles[hit]), r[hit] * np.sin(angles[hit])])


def outline_points(pose: np.ndarray, boxes: list[Box2D], spacing: float = 0.01) -> np.ndarray:
    """Box outlines sampled every ``spacing`` in base_link (a perfect obstacle memory)."""
    pts = []
    for box in boxes:
        lo, hi = box.lo, box.hi
        for t in np.linspace(0.0, 1.0, int(max(hi - lo) / spacing) + 2):
            x, y = lo + t * (hi - lo)
            pts += [[x, lo[1]], [x, hi[1]], [lo[0], y], [hi[0], y]]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (np.array(pts) - pose[:2]) @ np.array([[c, -s], [s, c]])


def clearance(pose: np.ndarray, boxes: list[Box2D]) -> float:
    """Exact distance between the rotated footprint and the boxes (0 when they touch or overlap).

    Two disjoint convex polygons are nearest at a vertex of one of them.
    """
    c, s = math.cos(pose[2]), math.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    hx, hy = HALF
    corners = pose[:2] + np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) @ R.T
    best = math.inf
    for box in boxes:
        lo, hi = box.lo, box.hi
        d1 = np.hypot(*np.maximum(np.maximum(lo - corners, corners - hi), 0.0).T).min()
        box_corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        local = (box_corners - pose[:2]) @ R
        d2 = np.hypot(np.maximum(np.abs(local[:, 0]) - hx, 0.0),
                      np.maximum(np.abs(local[:, 1]) - hy, 0.0)).min()
        best = min(best, float(d1), float(d2))
    return best


def move(pose: np.ndarray, twist: np.ndarray, dt: float, substeps: int = 10) -> np.ndarray:
    """Kinematic base: integrate a base_link twist held for ``dt``."""
    for _ in range(substeps):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + dt / substeps * np.array([c * twist[0] - s * twist[1],
                                                s * twist[0] + c * twist[1], twist[2]])
    return pose


def closed_loop(flt: SafetyFilter, twist_des: np.ndarray, boxes: list[Box2D], pose0, seconds: float,
                memory: bool = False):
    """The filter driving a kinematic base whose velocity follows the command within the limits."""
    pose = np.asarray(pose0, dtype=float)
    prev = np.zeros(3)
    clearances, results = [], []
    for _ in range(round(seconds / DT)):
        pts = scan_points(pose, boxes)
        if memory:
            pts = np.vstack([pts, outline_points(pose, boxes)])
        res = flt.filter(twist_des, pts, DT, prev)
        # The base itself cannot change speed faster than its limits either.
        change = res.twist_base - prev
        assert math.hypot(change[0], change[1]) <= LIMITS.base_accel_mps2 * DT + 1e-9
        assert abs(change[2]) <= LIMITS.base_yaw_accel_radps2 * DT + 1e-9
        pose = move(pose, res.twist_base, DT)
        prev = res.twist_base
        clearances.append(clearance(pose, boxes))
        results.append(res)
    return pose, np.array(clearances), results


@pytest.fixture(scope="module")
def flt() -> SafetyFilter:
    return SafetyFilter(SafetyParams(), LIMITS, HALF)


WALL_AHEAD = [Box2D((2.0, 0.0), (0.2, 6.0))]  # face at x = 1.9


# --------------------------------------------------------------------------------------------------
# closed loops
# --------------------------------------------------------------------------------------------------
def test_pushing_straight_at_a_wall_stops_at_d_stop_within_one_cell(flt: SafetyFilter) -> None:
    _, cl, results = closed_loop(flt, np.array([1.1, 0.0, 0.0]), WALL_AHEAD, (0.0, 0.0, 0.0), 4.0)
    d_stop = flt.params.d_stop_m
    assert abs(cl[-1] - d_stop) <= 0.03
    assert cl.min() >= d_stop - 0.03
    assert results[-1].state == "stopped"
    assert results[-1].status_code == StatusCode.STOPPED_FOR_OBSTACLE
    assert np.all(np.abs(results[-1].twist_base) < 1e-6)
    # It reached the top speed on the way (the filter did not just creep).
    assert max(r.twist_base[0] for r in results) > 1.0


def test_a_45_degree_pull_into_a_wall_keeps_the_tangential_component(flt: SafetyFilter) -> None:
    v = 0.7
    _, cl, results = closed_loop(flt, np.array([v, v, 0.0]), WALL_AHEAD, (0.0, 0.0, 0.0), 4.0)
    final = results[-1].twist_base
    assert final[1] == pytest.approx(v, rel=2e-3)  # along the wall: kept
    assert abs(final[0]) < 1e-6  # into the wall: stopped
    assert abs(cl[-1] - flt.params.d_stop_m) <= 0.03
    assert results[-1].state == "slowing"


@pytest.mark.parametrize("yaw_rate", [2.0, -2.0])
def test_rotating_with_a_wall_5cm_from_the_long_side_keeps_clearance(flt: SafetyFilter,
                                                                     yaw_rate: float) -> None:
    wall_left = [Box2D((0.0, 0.5), (6.0, 0.1))]  # face at y = 0.45: 5 cm from the long side
    assert clearance(np.zeros(3), wall_left) == pytest.approx(0.05)
    pose, cl, _ = closed_loop(flt, np.array([0.0, 0.0, yaw_rate]), wall_left, (0, 0, 0), 2.0)
    assert cl.min() >= 0.0
    assert cl.min() >= 0.75 * flt.params.d_stop_m - 1e-3
    assert abs(pose[2]) < 0.05  # the turn was (almost) refused: a corner would have hit the wall


def test_yaw_rate_is_limited_near_a_wall_but_not_in_free_space(flt: SafetyFilter) -> None:
    # Spinning at 2 rad/s needs 2 rad to stop at 1 rad/s²: the corners sweep about 0.6 m.
    spin = np.array([0.0, 0.0, 2.0])
    free = flt.filter(spin, np.zeros((0, 2)), DT)
    assert free.state == "ok" and free.twist_base[2] == 2.0
    wall_left = [Box2D((0.0, 0.6), (6.0, 0.1))]  # 15 cm from the long side, inside the corners' circle
    near = flt.filter(spin, scan_points(np.zeros(3), wall_left), DT)
    assert near.state == "slowing"
    assert 0.05 < near.twist_base[2] < 1.0
    nearer = flt.filter(spin, scan_points(np.zeros(3), [Box2D((0.0, 0.55), (6.0, 0.1))]), DT)
    assert nearer.twist_base[2] < near.twist_base[2]
    # A wall beyond the circle the corners sweep (radius 0.625 m, plus d_stop) never limits yaw.
    outside = flt.filter(spin, scan_points(np.zeros(3), [Box2D((0.0, 0.75), (6.0, 0.1))]), DT)
    assert outside.state == "ok" and outside.twist_base[2] == 2.0


def test_motion_along_or_away_from_obstacles_passes_unchanged(flt: SafetyFilter) -> None:
    walls = [Box2D((0.0, 0.5), (6.0, 0.1)), Box2D((0.0, -0.5), (6.0, 0.1))]  # 5 cm both sides
    pts = np.vstack([scan_points(np.zeros(3), walls), outline_points(np.zeros(3), walls)])
    for twist in ([1.0, 0.0, 0.0], [-0.8, 0.0, 0.0]):  # along the corridor
        res = flt.filter(np.array(twist), pts, DT, np.array(twist))
        assert res.state == "ok"
        np.testing.assert_array_equal(res.twist_base, twist)
    pts_ahead = scan_points(np.zeros(3), WALL_AHEAD)
    for twist in ([-1.0, 0.3, 0.0], [0.0, 0.9, 0.0]):  # away from and along a wall ahead
        res = flt.filter(np.array(twist), pts_ahead, DT, np.array(twist))
        assert res.state == "ok"
        np.testing.assert_array_equal(res.twist_base, twist)


def test_disabled_filter_is_an_exact_pass_through() -> None:
    off = SafetyFilter(SafetyParams(enabled=False), LIMITS, HALF)
    rng = np.random.default_rng(3)
    pts = scan_points(np.array([1.394, 0.0, 0.0]), WALL_AHEAD)  # 2.6 cm from the wall
    for _ in range(20):
        twist = rng.normal(0.0, 2.0, 3)  # even beyond the limits: the thesis has none here
        res = off.filter(twist, pts, DT, np.zeros(3))
        np.testing.assert_array_equal(res.twist_base, twist)
        assert res.state == "ok"
    assert res.min_clearance_m == pytest.approx(0.026, abs=1e-9)


def test_random_worlds_and_requests_never_bring_the_footprint_within_the_verified_clearance(
        flt: SafetyFilter) -> None:
    rng = np.random.default_rng(11)
    worst = math.inf
    for _ in range(6):
        boxes = []
        for _ in range(int(rng.integers(3, 6))):
            c = rng.uniform(-2.0, 2.0, 2)
            if np.all(np.abs(c) < 1.0):
                c = c / np.max(np.abs(c)) * 1.1
            boxes.append(Box2D(tuple(c), tuple(rng.uniform(0.1, 1.0, 2))))
        pose = np.array([0.0, 0.0, rng.uniform(-math.pi, math.pi)])
        if clearance(pose, boxes) < 0.06:
            continue
        prev = np.zeros(3)
        for k in range(150):
            if k % 30 == 0:  # an adversarial human: a new random pull every 0.3 s
                twist_des = rng.uniform(-1.0, 1.0, 3) * np.array([1.5, 1.5, 2.5])
            pts = np.vstack([scan_points(pose, boxes, 541), outline_points(pose, boxes, 0.02)])
            res = flt.filter(twist_des, pts, DT, prev)
            u = res.twist_base
            assert np.all(np.isfinite(u))
            assert math.hypot(u[0], u[1]) <= LIMITS.base_speed_mps + 1e-9
            assert abs(u[2]) <= LIMITS.base_yaw_rate_radps + 1e-9
            assert math.hypot(*(u - prev)[:2]) <= LIMITS.base_accel_mps2 * DT + 1e-9
            assert abs(u[2] - prev[2]) <= LIMITS.base_yaw_accel_radps2 * DT + 1e-9
            pose = move(pose, u, DT)
            prev = u
            worst = min(worst, clearance(pose, boxes))
    # The verified clearance, less the 2 cm point spacing of the memory (a corner between points).
    assert worst >= 0.75 * flt.params.d_stop_m - 0.011


# --------------------------------------------------------------------------------------------------
# inputs and results
# --------------------------------------------------------------------------------------------------
def test_non_finite_requests_and_points_give_finite_commands(flt: SafetyFilter) -> None:
    pts = np.vstack([scan_points(np.zeros(3), WALL_AHEAD), [[np.nan, 1.0], [np.inf, -np.inf]]])
    prev = np.array([0.5, 0.0, 0.2])
    res = flt.filter(np.array([np.nan, 0.0, 1.0]), pts, DT, prev)
    assert np.all(np.isfinite(res.twist_base))
    # A broken request brakes from the previous command within the limits.
    assert np.all(np.abs(res.twist_base) <= np.abs(prev))
    with pytest.raises(InputError, match="points_base"):
        flt.filter(np.zeros(3), np.zeros((4, 3)), DT)
    with pytest.raises(InputError, match="dt_s"):
        flt.filter(np.zeros(3), pts, 0.0)
    with pytest.raises(InputError, match="twist_base"):
        flt.filter(np.zeros(4), pts, DT)


def test_points_deep_inside_the_footprint_are_ignored_as_artefacts(flt: SafetyFilter) -> None:
    res = flt.filter(np.array([1.0, 0.0, 1.0]), np.array([[0.0, 0.0], [0.2, -0.1]]), DT)
    assert res.state == "ok" and res.min_clearance_m == math.inf


# --------------------------------------------------------------------------------------------------
# building blocks
# --------------------------------------------------------------------------------------------------
def _brute_force_projection(z0: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Best feasible KKT point over every active set of at most n constraints."""
    best = None
    for k in range(z0.size + 1):
        for S in itertools.combinations(range(b.size), k):
            if S:
                N = A[list(S)]
                try:
                    lam = np.linalg.solve(N @ N.T, N @ z0 - b[list(S)])
                except np.linalg.LinAlgError:
                    continue
                if np.any(lam < -1e-9):
                    continue
                z = z0 - N.T @ lam
            else:
                z = z0.copy()
            if np.all(A @ z - b <= 1e-7):
                f = float(np.sum((z - z0) ** 2))
                if best is None or f < best[0] - 1e-12:
                    best = (f, z)
    return None if best is None else best[1]


def test_projection_matches_brute_force_active_set_enumeration() -> None:
    rng = np.random.default_rng(1)
    infeasible = 0
    for trial in range(400):
        n, m = int(rng.integers(2, 5)), int(rng.integers(1, 8))
        A = rng.normal(size=(m, n))
        b = rng.normal(size=m) if trial % 2 else np.abs(rng.normal(size=m))
        z0 = rng.normal(size=n) * 3.0
        res = project_onto_polyhedron(z0, A, b)
        ref = _brute_force_projection(z0, A, b)
        if ref is None:
            infeasible += 1
            assert not res.feasible
        else:
            assert res.feasible
            np.testing.assert_allclose(res.z, ref, atol=1e-7)
            assert len(res.active) <= n and np.all(res.multipliers >= -1e-12)
    assert 0 < infeasible < 400  # both outcomes were exercised


def test_daqp_projection_equals_the_hand_written_dual_active_set_solver_it_replaced() -> None:
    # Issue 12: the library solver must give the reference's solution and feasibility verdict on
    # problems shaped like the filter's (speed and acceleration 16-gons, yaw interval, point rows).
    from reference.qp_dual_active_set import project_onto_polyhedron as reference

    rng = np.random.default_rng(5)
    ang = 2.0 * np.pi * (np.arange(16) + 0.5) / 16
    poly = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(16)])
    verdicts = set()
    for _ in range(300):
        m = int(rng.integers(5, 200))
        z0 = rng.normal(0.0, 0.5, 3)
        rows = np.column_stack([rng.normal(size=(m, 2)), rng.normal(0.0, 0.3, m)])
        A = np.vstack([poly, poly, [[0, 0, 1], [0, 0, -1]],
                       rows / np.linalg.norm(rows, axis=1)[:, None]])
        b = np.concatenate([np.full(16, 1.1), 0.9 * poly[:, :2] @ z0[:2] + 0.05, [2.0, 2.0],
                            rng.uniform(-0.1, 0.6, m)])
        ours, ref = project_onto_polyhedron(z0, A, b), reference(z0, A, b)
        assert ours.feasible == ref.feasible
        verdicts.add(ours.feasible)
        if ref.feasible:
            np.testing.assert_allclose(ours.z, ref.z, atol=1e-9)
            assert set(ours.active) <= set(ref.active) | set(np.flatnonzero(A @ ref.z - b > -1e-9))
    assert verdicts == {True, False}


def test_projection_handles_many_nearly_parallel_constraints() -> None:
    angles = np.linspace(-0.01, 0.01, 500)  # a dense wall of almost identical rows
    A = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    b = np.full(angles.size, 0.2)
    res = project_onto_polyhedron(np.array([1.0, 0.3, 0.5]), A, b)
    assert res.feasible
    assert np.all(A @ res.z - b <= 1e-9)
    assert res.z[2] == pytest.approx(0.5, abs=1e-12)
    assert res.z[0] == pytest.approx(0.2 / math.cos(0.01) - 0.3 * math.tan(0.01), abs=2e-3)


def test_braking_speed_is_the_inverse_of_the_stopping_distance() -> None:
    budgets = np.array([0.0, 1e-6, 0.01, 0.1, 1.0, 3.0])
    for decel, delay in ((2.5, 0.01), (1.0, 0.0), (0.7, 0.05)):
        v = braking_speed(budgets, decel, delay)
        # Closed form: v τ + v² / (2a) = budget.
        np.testing.assert_allclose(v * delay + v * v / (2 * decel), budgets, atol=1e-15)
        np.testing.assert_allclose(stopping_distance(v, decel, delay), budgets, atol=1e-15)
    assert braking_speed(-1.0, 2.5, 0.01) == 0.0


def test_braking_maneuver_matches_the_closed_forms() -> None:
    # Straight: held for τ, then steps of a·dt down to zero: distance v τ + Σ (v − j a dt) dt.
    v, a, dt, hold = 1.0, 2.5, 0.01, 0.01
    poses, _ = backup_poses(np.array([v, 0.0, 0.0]), dt, hold, a, 1.0)
    n = math.ceil(v / (a * dt))
    expected = v * hold + sum(max(v - j * a * dt, 0.0) * dt for j in range(1, n + 1))
    assert poses[-1, 0] == pytest.approx(expected, abs=1e-12)
    assert abs(poses[-1, 1]) < 1e-15 and poses[-1, 2] == 0.0
    # Turning while driving: the exact SE(2) steps agree with a fine Euler integration.
    twist = np.array([0.6, -0.2, 1.2])
    poses, _ = backup_poses(twist, dt, hold, a, 1.0)
    pose = np.zeros(3)
    cmd = twist.copy()
    for j in range(poses.shape[0] - 1):
        for _ in range(1000):
            pose = move(pose, cmd, (hold if j == 0 else dt) / 1000, substeps=1)
        cmd = brake_once(cmd, dt, a, 1.0)
    np.testing.assert_allclose(poses[-1], pose, atol=2e-6)


def test_braking_maneuver_clearance_bounds_the_continuous_motion() -> None:
    twist = np.array([0.8, 0.3, -0.9])
    poses, _ = backup_poses(twist, DT, DT, 2.5, 1.0)
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.0, 2.0, size=(300, 2))
    pts = pts[rectangle_signed_distance((0, 0, 0), HALF, pts).distance_m > 0.3]
    bound = backup_clearance(twist, pts, HALF, DT, DT, 2.5, 1.0)
    # Dense reference along the same maneuver (every step cut into 50 pieces).
    pose, cmd, true_min = np.zeros(3), twist.copy(), math.inf
    for _ in range(poses.shape[0] - 1):
        for _ in range(50):
            pose = move(pose, cmd, DT / 50, substeps=1)
            true_min = min(true_min, float(rectangle_signed_distance(pose, HALF, pts).distance_m.min()))
        cmd = brake_once(cmd, DT, 2.5, 1.0)
    assert bound <= true_min + 1e-9
    assert bound >= true_min - 0.05  # and not uselessly loose
