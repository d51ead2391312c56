"""The compiled direction proposal (issue 16) equals the numpy proposal it replaced (tests/reference),
on seeded random walls, posts and pulls: to the bit, except the face angle, which the compiled step
takes from the closed-form least-squares slope where the reference calls ``np.polyfit``: within
1e-12 rad (measured: 1e-14). Only thresholds read the angle (``face_angle_on_rad``,
``face_angle_off_rad``), and every decision, force and state is checked to the bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from loadshare.obstacles.direction import DirectionProposal, free_lane_shifts
from loadshare.params import FieldParams
from reference.direction_proposal import DirectionProposal as ReferenceProposal
from reference.direction_proposal import free_lane_shifts as reference_free_lane_shifts

ANGLE_TOLERANCE_RAD = 1e-12


def _assert_same_result(a: object, b: object) -> None:
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        if f.name == "face_angle_rad":
            np.testing.assert_allclose(getattr(a, f.name), getattr(b, f.name), rtol=0.0,
                                       atol=ANGLE_TOLERANCE_RAD, err_msg=f.name)
        else:
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


def _world(rng: np.random.Generator) -> np.ndarray:
    parts = []
    for _ in range(int(rng.integers(1, 5))):
        p0 = rng.uniform(-2.0, 2.0, 2)
        p1 = p0 + rng.uniform(-2.0, 2.0, 2)
        n = int(rng.integers(2, 60))
        t = np.linspace(0.0, 1.0, n)[:, None]
        parts.append(p0 + t * (p1 - p0) + rng.normal(0.0, 0.005, (n, 2)))
    return np.vstack(parts)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("with_board", [False, True])
def test_compiled_proposal_equals_the_numpy_reference(seed: int, with_board: bool) -> None:
    rng = np.random.default_rng(seed)
    params = FieldParams()
    ours, ref = DirectionProposal(params), ReferenceProposal(params)
    pose = np.zeros(3)
    board = np.array([0.6, 0.0, 0.1]) if with_board else None
    angle = rng.uniform(-math.pi, math.pi)
    for step in range(150):
        if step % 50 == 0:
            pts = _world(rng)
        if step % 30 == 0:
            angle = rng.uniform(-math.pi, math.pi)
        force = rng.uniform(0.0, 20.0)
        wrench = np.array([force * math.cos(angle), force * math.sin(angle), 0.0, 0.0, 0.0, 0.0])
        a = ours.update(pose, wrench, pts, 0.01, board)
        b = ref.update(pose, wrench, pts, 0.01, board)
        _assert_same_result(a, b)
        pose = pose + np.array([0.002 * math.cos(angle), 0.002 * math.sin(angle), rng.normal(0.0, 0.003)])


def test_the_face_slope_is_numpys_line_fit_to_1e_12() -> None:
    """The closed-form slope against ``np.polyfit(x, y, 1)[0]``: faces of 3 to 300 points, 0.2 to
    3 m wide (the proposal fits only faces at least 0.2 m wide), at any offset, at angles up to
    80° and with no noise to 5 cm of noise."""
    from loadshare.obstacles._direction_kernels import face_slope

    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(5000):
        n = int(rng.integers(3, 300))
        span = rng.uniform(0.2, 3.0)
        x = rng.uniform(0.0, span, n) + rng.uniform(-3.0, 3.0)
        x[0], x[1] = x.min(), x.min() + span
        truth = math.tan(rng.uniform(-1.4, 1.4))
        y = rng.uniform(-3.0, 3.0) + truth * x + rng.normal(0.0, rng.choice([0.0, 0.003, 0.05]), n)
        ref = np.polyfit(x, y, 1)[0]
        err = abs(face_slope(x, y) - ref) / max(1.0, abs(ref))
        worst = max(worst, err)
        assert err <= 1e-12, (n, span, truth)
        assert abs(math.atan(abs(face_slope(x, y))) - math.atan(abs(ref))) <= ANGLE_TOLERANCE_RAD
    assert worst > 0.0  # the two roundings do differ: the tolerance is needed, and it holds


def test_compiled_free_lane_shifts_equal_the_reference_with_ties() -> None:
    rng = np.random.default_rng(7)
    for _ in range(500):
        n = int(rng.integers(0, 40))
        b = np.round(rng.uniform(-2.0, 2.0, n), 2)  # ties too
        lo, hi = b - 0.4, b + 0.4
        t_min, t_max, margin = -rng.uniform(0.0, 3.0), rng.uniform(0.0, 3.0), rng.uniform(0.0, 0.1)
        assert free_lane_shifts(lo, hi, t_min, t_max, margin) == reference_free_lane_shifts(
            lo, hi, t_min, t_max, margin)


def _dead_end(rng: np.random.Generator, depth_m: float, half_width_m: float) -> np.ndarray:
    """A U of walls around the robot's front: a face at ``depth_m`` ahead (+x), sides at ±half_width."""
    x = np.linspace(-1.0, depth_m, 80)
    y = np.linspace(-half_width_m, half_width_m, 60)
    walls = [np.column_stack([np.full_like(y, depth_m), y]),
             np.column_stack([x, np.full_like(x, half_width_m)]),
             np.column_stack([x, np.full_like(x, -half_width_m)])]
    pts = np.vstack(walls)
    return pts + rng.normal(0.0, 0.003, pts.shape)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_proposal_equals_the_reference_in_a_dead_end_and_after_it(seed: int) -> None:
    """The stateful branches the random walls rarely reach: a stalled pull into a U (engaged, no
    free side, blocked after blocked_confirm_s), the pull let go (the engagement and the side held
    for hold_s, then dropped), a U with one open side (a side chosen and slid toward), and a lone
    face whose other side becomes nearer by less than switch_margin_m while the pull is let go
    for 2.3 s (engaged for hold_s, the side remembered for hold_s more, then chosen afresh)."""
    rng = np.random.default_rng(seed)
    params = FieldParams()
    ours, ref = DirectionProposal(params), ReferenceProposal(params)
    pose = np.array([0.0, 0.0, rng.normal(0.0, 0.05)])
    seen = {"blocked": 0, "engaged": 0, "released": 0, "side": 0}
    for step in range(1200):
        if step in (0, 400, 550):
            # a closed U first, then one open to a random side (its wall moved out of reach), then
            # a lone face with both sides open
            pts = _dead_end(rng, 0.48 + params.engage_distance_m * rng.uniform(0.3, 0.9), 0.5)
            if step == 400:
                pts = pts[pts[:, 1] * (1.0 if rng.uniform() < 0.5 else -1.0) < 0.45]
            if step == 550:
                pts = pts[np.abs(pts[:, 1]) < 0.45]
                side = 1.0 if rng.uniform() < 0.5 else -1.0
                pts[:, 1] -= 0.05 * side  # that side nearer
        if step == 850:
            pts[:, 1] += 0.07 * side  # now the other side, by less than switch_margin_m
        # let go, then pull again: 1.8 s, 0.6 s (shorter than hold_s: still engaged), 2.3 s
        paused = 150 <= step < 330 or 700 <= step < 760 or 850 <= step < 1080
        force = 0.0 if paused else rng.uniform(5.0, 25.0)
        wrench = np.array([force, rng.normal(0.0, 0.5), 0.0, 0.0, 0.0, 0.0])
        a = ours.update(pose, wrench, pts, 0.01, None)
        b = ref.update(pose, wrench, pts, 0.01, None)
        _assert_same_result(a, b)
        seen["blocked"] += a.blocked
        seen["engaged"] += a.engaged
        seen["released"] += (150 <= step < 330) and not a.engaged
        seen["side"] += a.side != 0
        pose = pose + np.array([rng.normal(0.0, 2e-4), rng.normal(0.0, 2e-4), 0.0])  # stalled
    assert seen["blocked"] > 0 and seen["engaged"] > 0 and seen["released"] > 0 and seen["side"] > 0, seen


def test_pull_frame_coordinates_equal_numpy_with_non_finite_rows_and_a_single_point() -> None:
    from loadshare.obstacles._direction_kernels import pull_frame_coordinates

    rng = np.random.default_rng(11)
    for n in (*range(1, 30), 200, 1001):
        for _ in range(10):
            pts = rng.uniform(-6.0, 6.0, (n, 2))
            bad = rng.uniform(size=n) < 0.2
            pts[bad, int(rng.integers(0, 2))] = rng.choice([np.nan, np.inf, -np.inf])
            pose = rng.uniform(-1.0, 1.0, 3)
            yaw = float(rng.uniform(-math.pi, math.pi))
            ux, uy = math.cos(yaw), math.sin(yaw)
            # the numpy code it replaced
            kept = pts[np.all(np.isfinite(pts), axis=1)]
            rel = kept - pose[:2]
            a, b = pull_frame_coordinates(pts, float(pose[0]), float(pose[1]), ux, uy)
            assert np.array_equal(a, rel @ np.array([ux, uy]))
            assert np.array_equal(b, rel @ np.array([-uy, ux]))
