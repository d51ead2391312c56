"""The footprint-aware obstacle field: barrier, soft-min blending, gradient, torque, filter, closed loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from loadshare.admittance import TwoMassAdmittance
from loadshare.errors import InputError, ParameterError
from loadshare.footprint import rectangle_signed_distance
from loadshare.io_types import ScanInput
from loadshare.obstacles.field import BLEND_CUTOFF, ObstacleField, barrier
from loadshare.obstacles.memory import ObstacleMemory
from loadshare.params import AdmittanceParams, ControllerParams, FieldParams, from_dict
from loadshare.synthetic import Box2D, cast_rays_2d

HALF = (0.48, 0.40)


def wall_points(x0: float, x1: float, y: float, step: float = 0.05) -> np.ndarray:
    xs = np.arange(x0, x1 + 1e-9, step)
    return np.column_stack([xs, np.full_like(xs, y)])


def corridor_points(half_width: float, x0: float = -1.5, x1: float = 1.5) -> np.ndarray:
    return np.vstack([wall_points(x0, x1, half_width), wall_points(x0, x1, -half_width)])


def field_with(points: np.ndarray, pose=(0.0, 0.0, 0.0), params: FieldParams | None = None,
               confidence: np.ndarray | None = None, board=None) -> ObstacleField:
    f = ObstacleField(params or FieldParams(), HALF)
    f.update(points, np.asarray(pose, dtype=float), confidence, board)
    return f


# ------------------------------------------------------------------------------------------ barrier
def test_barrier_is_zero_with_zero_slope_at_the_influence_distance_and_saturates_at_contact() -> None:
    p = FieldParams()
    d = np.array([p.influence_m, p.influence_m + 0.1, 0.0, -0.05])
    u, du = barrier(d, p)
    assert u[0] == 0.0 and du[0] == 0.0 and u[1] == 0.0 and du[1] == 0.0
    assert du[2] == pytest.approx(-p.contact_force_n) and du[3] == pytest.approx(-p.contact_force_n)
    assert u[2] == pytest.approx(p.contact_force_n * p.influence_m / (p.barrier_exponent + 1.0))


def test_barrier_derivative_matches_finite_differences_and_is_continuous() -> None:
    p = FieldParams()
    d = np.linspace(-0.1, p.influence_m + 0.1, 2001)
    h = 1e-7
    u_plus, _ = barrier(d + h, p)
    u_minus, _ = barrier(d - h, p)
    _, du = barrier(d, p)
    np.testing.assert_allclose((u_plus - u_minus) / (2 * h), du, atol=1e-5)
    # C¹: the derivative has no jump anywhere (largest step between neighbours is tiny).
    assert np.max(np.abs(np.diff(du))) < 0.05


# ------------------------------------------------------------------------------------------ gradient
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_matches_finite_differences_of_the_potential_in_x_y_and_yaw(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(-1.2, 2.6, 600), rng.uniform(-0.9, 0.9, 600)])
    pts = pts[np.abs(pts[:, 1]) > 0.45]
    pose = np.array([0.05, -0.02, 0.12])
    board = np.array([1.0, 0.02, 0.05])
    f = field_with(pts, pose, confidence=rng.uniform(0.2, 1.0, len(pts)), board=board)
    u, grad = f.potential_and_gradient(pose, board)
    assert u > 0.0 and np.linalg.norm(grad) > 0.1
    h = 1e-6
    fd = np.array([(f.potential_and_gradient(pose + h * e, board)[0] - f.potential_and_gradient(pose - h * e, board)[0])
                   / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("point", [(0.7, 0.5), (-0.3, -0.52), (0.2, 0.1), (1.5, 0.09), (1.95, -0.02)])
def test_one_point_gradient_is_the_barrier_slope_times_the_footprint_distance_gradient(point) -> None:
    """The field's own distance pass agrees with loadshare.footprint for base and board."""
    p = FieldParams()
    pose = np.array([0.02, -0.01, 0.07])
    board = np.array([1.0, 0.02, 0.04])
    pt = np.array([point])
    f = field_with(pt, pose, board=board)
    u, grad = f.potential_and_gradient(pose, board)
    base = rectangle_signed_distance(pose, HALF, pt)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    pose_board = np.array([pose[0] + c * board[0] - s * board[1], pose[1] + s * board[0] + c * board[1],
                           pose[2] + board[2]])
    half = 0.5 * 0.9144
    brd = rectangle_signed_distance(pose_board, (half, 0.05), pt, (half, 0.0))
    g_board = brd.grad_pose[0].copy()
    g_board[2] += g_board[0] * (-s * board[0] - c * board[1]) + g_board[1] * (c * board[0] - s * board[1])
    res = f.query(pose, 0.01, board)
    # each rectangle keeps only the points within its reach (the other clearance then reads inf)
    assert math.isfinite(res.clearance_base_m) or math.isfinite(res.clearance_board_m)
    if math.isfinite(res.clearance_base_m):
        assert res.clearance_base_m == pytest.approx(float(base.distance_m[0]), abs=1e-12)
    if math.isfinite(res.clearance_board_m):
        assert res.clearance_board_m == pytest.approx(float(brd.distance_m[0]), abs=1e-12)
    d_near = min(float(base.distance_m[0]), float(brd.distance_m[0]))
    if d_near > -p.ignore_inside_m and max(base.distance_m[0], brd.distance_m[0]) >= BLEND_CUTOFF * p.influence_m:
        expected_u, slope = barrier(np.array([d_near]), p)
        g_near = base.grad_pose[0] if base.distance_m[0] < brd.distance_m[0] else g_board
        assert u == pytest.approx(float(expected_u[0]), abs=1e-12)
        np.testing.assert_allclose(grad, slope[0] * g_near, atol=1e-12)


def test_wrench_is_minus_the_gradient_rotated_into_base_axes() -> None:
    pts = np.array([[0.7, 0.6], [0.2, 0.55], [-0.6, -0.5]])
    pose = np.array([0.1, 0.0, 0.7])
    f = field_with(pts, pose, FieldParams(lowpass_cutoff_hz=0.0, rate_limit_force_nps=0.0,
                                          rate_limit_torque_nmps=0.0))
    _, grad = f.potential_and_gradient(pose)
    res = f.query(pose, 0.01)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    expected = np.array([-(c * grad[0] + s * grad[1]), -(-s * grad[0] + c * grad[1]), -grad[2]])
    np.testing.assert_allclose(res.wrench_raw, expected, atol=1e-12)
    np.testing.assert_allclose(res.wrench_obs, expected, atol=1e-12)


# ------------------------------------------------------------------------------------------ blending
def test_one_point_gives_the_barrier_of_its_clearance_however_often_it_is_listed() -> None:
    p = FieldParams()
    pt = np.array([[0.48 + 0.1, 0.0]])
    u_once, _ = field_with(pt).potential_and_gradient(np.zeros(3))
    u_many, _ = field_with(np.repeat(pt, 50, axis=0)).potential_and_gradient(np.zeros(3))
    expected, _ = barrier(np.array([0.1]), p)
    assert u_once == pytest.approx(float(expected[0]), rel=1e-12)
    assert u_many == pytest.approx(u_once, rel=1e-12)


def test_a_wall_face_ahead_pushes_straight_back_and_bounded_by_the_contact_force() -> None:
    p = FieldParams()
    pts = np.column_stack([np.full(41, 0.58), np.linspace(-1.0, 1.0, 41)])
    res = field_with(pts, params=dataclasses.replace(p, lowpass_cutoff_hz=0.0)).query(np.zeros(3), 0.01)
    fx, fy, tz = res.wrench_raw
    assert fx < 0.0 and abs(fy) < 1e-9 and abs(tz) < 1e-9
    assert abs(fx) <= p.contact_force_n
    assert res.clearance_m == pytest.approx(0.10)


@pytest.mark.parametrize("half_width", [0.45, 0.55])
def test_lateral_force_is_continuous_and_zero_on_the_centre_line_of_a_symmetric_corridor(half_width: float) -> None:
    f = field_with(corridor_points(half_width))
    ys = np.linspace(-0.04, 0.04, 801)
    fy = np.array([f.potential_and_gradient(np.array([0.0, y, 0.0]))[1][1] for y in ys])  # ∂U/∂y
    force_y = -fy
    centre = np.argmin(np.abs(ys))
    assert abs(force_y[centre]) < 1e-9
    # restoring and without a flip: positive left of the centre line... pushes back toward it
    assert np.all(force_y[ys < -1e-9] > 0.0) and np.all(force_y[ys > 1e-9] < 0.0)
    # continuous: the step between samples 0.1 mm apart stays small (a sign flip would be ~2|F|)
    step = np.max(np.abs(np.diff(force_y)))
    assert step < 0.02 * np.max(np.abs(force_y))
    # and smooth through zero: the slope at the centre matches the secant over ±1 mm
    near = np.abs(ys) <= 0.001 + 1e-12
    slope = np.polyfit(ys[near], force_y[near], 1)[0]
    assert slope < 0.0


@pytest.mark.parametrize("yaw", [0.05, 0.15])
def test_rotation_toward_a_wall_produces_a_restoring_torque(yaw: float) -> None:
    pts = wall_points(-2.0, 2.0, 0.55)  # a wall on the left, 0.15 m from the side
    f = field_with(pts)
    _, g0 = f.potential_and_gradient(np.zeros(3))
    _, g_ccw = f.potential_and_gradient(np.array([0.0, 0.0, yaw]))
    _, g_cw = f.potential_and_gradient(np.array([0.0, 0.0, -yaw]))
    assert abs(g0[2]) < 1e-9  # aligned: no torque
    assert -g_ccw[2] < 0.0 and -g_cw[2] > 0.0  # τ_z = −∂U/∂yaw turns the robot back
    assert -g_ccw[2] == pytest.approx(g_cw[2], rel=1e-9)  # mirror symmetry


def test_an_aged_cell_counts_as_farther_away_and_a_forgotten_one_not_at_all() -> None:
    p = FieldParams()
    pt = np.array([[0.58, 0.0]])
    fresh, _ = field_with(pt, confidence=np.array([1.0])).potential_and_gradient(np.zeros(3))
    aged, _ = field_with(pt, confidence=np.array([0.5])).potential_and_gradient(np.zeros(3))
    gone, _ = field_with(pt, confidence=np.array([0.0])).potential_and_gradient(np.zeros(3))
    expected, _ = barrier(np.array([0.1 + 0.5 * p.memory_fade_m]), p)
    assert fresh > aged > gone == 0.0
    assert aged == pytest.approx(float(expected[0]))


def test_the_board_rectangle_adds_clearance_and_a_torque_through_its_lever() -> None:
    p = FieldParams()
    board = np.array([1.0, 0.0, 0.0])  # grasp 1 m ahead, board along x to 1.9144 m
    pt = np.array([[1.6, 0.12]])  # 0.07 m left of the board, far from the base
    with_board = field_with(pt, params=p, board=board).query(np.zeros(3), 0.01, board)
    without = field_with(pt, params=dataclasses.replace(p, include_board=False), board=board).query(
        np.zeros(3), 0.01, board)
    assert without.n_points == 0 or np.allclose(without.wrench_raw, 0.0)
    assert with_board.clearance_board_m == pytest.approx(0.07)
    fx, fy, tz = with_board.wrench_raw
    # (the base, 1.1 m from the point, keeps a soft-min weight of e^(−13): a micro-newton share)
    assert fy < 0.0 and abs(fx) < 1e-4 * abs(fy)
    assert tz == pytest.approx(1.6 * fy, rel=1e-4)  # force on the board at x = 1.6 m: τ = x·F_y


def test_points_beyond_the_influence_give_no_force_and_no_points_give_infinite_clearance() -> None:
    far = field_with(np.array([[3.0, 0.0], [0.0, 2.0]]))
    res = far.query(np.zeros(3), 0.01)
    assert np.all(res.wrench_raw == 0.0) and res.potential_j == 0.0
    empty = ObstacleField(FieldParams()).query(np.zeros(3), 0.01)
    assert math.isinf(empty.clearance_m) and np.all(empty.wrench_obs == 0.0)


def test_update_keeps_only_points_within_reach_and_drops_non_finite_ones() -> None:
    p = FieldParams()
    reach = math.hypot(*HALF) + BLEND_CUTOFF * p.influence_m + p.select_margin_m
    pts = np.array([[reach - 0.01, 0.0], [reach + 0.01, 0.0], [np.nan, 0.0], [0.0, -(reach - 0.2)]])
    f = ObstacleField(p, HALF)
    assert f.update(pts, np.zeros(3)) == 2
    with pytest.raises(InputError, match="pose_odom"):
        f.update(pts, np.array([0.0, np.nan, 0.0]))


# ------------------------------------------------------------------------------------------ filter
def test_output_is_low_passed_and_rate_limited_but_converges_to_the_raw_force() -> None:
    p = FieldParams(lowpass_cutoff_hz=5.0, rate_limit_force_nps=100.0, rate_limit_torque_nmps=50.0)
    f = field_with(np.array([[0.55, 0.0]]), params=p)
    dt = 0.01
    out = [f.query(np.zeros(3), dt) for _ in range(300)]
    raw = out[0].wrench_raw
    fx = np.array([o.wrench_obs[0] for o in out])
    assert abs(fx[0]) < abs(raw[0])
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], fx]))) <= p.rate_limit_force_nps * dt + 1e-12)
    assert fx[-1] == pytest.approx(raw[0], rel=1e-6)
    # first order: after one time constant (rate limit inactive) about 63 % of a small step
    g = field_with(np.array([[0.72, 0.0]]), params=dataclasses.replace(p, rate_limit_force_nps=1e6))
    steps = round(1.0 / (2 * math.pi * p.lowpass_cutoff_hz) / dt)
    vals = [g.query(np.zeros(3), dt).wrench_obs[0] for _ in range(steps)]
    target = g.query(np.zeros(3), dt).wrench_raw[0]
    assert vals[-1] / target == pytest.approx(1 - math.exp(-steps * dt * 2 * math.pi * p.lowpass_cutoff_hz), rel=1e-9)


def test_invalid_field_params_are_rejected_with_the_field_name() -> None:
    with pytest.raises(ParameterError, match="temperature_m"):
        FieldParams(temperature_m=0.0)
    with pytest.raises(ParameterError, match="barrier_exponent"):
        FieldParams(barrier_exponent=0.5)
    with pytest.raises(ParameterError, match=r"field_model\.face_angle_off_rad"):
        from_dict(ControllerParams, {"field_model": {"face_angle_on_rad": 0.6, "face_angle_off_rad": 0.5}})
    assert from_dict(ControllerParams, {"field_model": {"influence_m": 0.3}}).field_model.influence_m == 0.3


# ------------------------------------------------------------------------------------------ closed loop
BEAMS = -0.75 * np.pi + np.arange(1081) * 1.5 * np.pi / 1080


def box_clearance(pose: np.ndarray, box: Box2D) -> float:
    """Exact distance between the rotated base rectangle and an axis-aligned box (0 when touching).

    Disjoint convex polygons are nearest at a vertex of one of them: the smallest vertex-to-polygon
    distance both ways.
    """
    c, s = math.cos(pose[2]), math.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    corners = np.array([[HALF[0], HALF[1]], [-HALF[0], HALF[1]], [-HALF[0], -HALF[1]], [HALF[0], -HALF[1]]])
    world = pose[:2] + corners @ R.T
    d1 = np.hypot(*np.maximum(np.maximum(box.lo - world, world - box.hi), 0.0).T)
    lo, hi = box.lo, box.hi
    local = (np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]) - pose[:2]) @ R
    d2 = np.hypot(np.maximum(np.abs(local[:, 0]) - HALF[0], 0.0), np.maximum(np.abs(local[:, 1]) - HALF[1], 0.0))
    return float(min(d1.min(), d2.min()))


def run_corridor(half_width: float, y0: float, seed: int = 0, duration_s: float = 25.0) -> dict[str, np.ndarray]:
    """Admittance (6.3)–(6.4) + a kinematic base + an analytic noisy LIDAR + memory + field.

    The partner pulls with 10 N along odom x at the grasp; the base follows the virtual twist.
    """
    rng = np.random.default_rng(seed)
    p = FieldParams()
    adm = TwoMassAdmittance(AdmittanceParams())
    mem, fld = ObstacleMemory(p, HALF), ObstacleField(p, HALF)
    boxes = [Box2D((4.5, half_width + 0.05), (6.0, 0.1)), Box2D((4.5, -half_width - 0.05), (6.0, 0.1))]
    pose = np.array([0.0, y0, 0.0])
    dt = 0.01
    laser = np.array([0.393, 0.0, 0.0])
    ys, vys, clear = [], [], []
    for k in range(round(duration_s / dt)):
        t = k * dt
        c, s = math.cos(pose[2]), math.sin(pose[2])
        if k % 4 == 0:
            origin = pose[:2] + np.array([c * laser[0], s * laser[0]])
            r = cast_rays_2d(origin, pose[2] + BEAMS, boxes, 10.0)
            r = np.where(np.isfinite(r), np.clip(r + rng.normal(0.0, 0.04, r.size), 0.06, 9.99), r)
            mem.insert_scan(ScanInput(r, float(BEAMS[0]), float(BEAMS[1] - BEAMS[0]), 0.06, 10.0, t), pose, laser)
            pts, conf = mem.points(t)
            fld.update(pts, pose, conf)
        f_base = np.array([10.0 * c, -10.0 * s])
        res = fld.query(pose, dt)
        twist = adm.step(np.array([f_base[0], f_base[1], 0, 0, 0, 0]), res.wrench_obs, dt).twist_base_des
        pose = pose + dt * np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]])
        ys.append(pose[1])
        vys.append(twist[1])
        clear.append(min(box_clearance(pose, box) for box in boxes))
        if pose[0] > 8.0:
            break
    return {"y": np.array(ys), "vy": np.array(vys), "x_end": np.array(pose[0]), "clearance": np.array(clear)}


def test_closed_loop_a_090_corridor_is_passed_centred_without_contact_or_oscillation() -> None:
    run = run_corridor(0.45, y0=0.0)
    assert run["x_end"] > 8.0  # through the 6 m corridor and out
    assert run["clearance"].min() > 0.03  # 0.05 m geometric; noise σ 0.04 m on every beam
    inside = np.abs(run["y"]) < 0.45
    assert np.sqrt(np.mean(run["vy"][inside] ** 2)) < 0.01  # lateral oscillation RMS [m/s]
