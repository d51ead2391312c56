"""Noise-robust safety points (safety/scan_points.py) against the true geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.footprint import rectangle_signed_distance
from loadshare.io_types import ScanInput
from loadshare.obstacles.memory import ObstacleMemory
from loadshare.params import FieldParams, SafetyParams
from loadshare.safety.scan_points import ScanFusion, expected_ranges, novel_scan_points
from loadshare.synthetic import Box2D, cast_rays_2d

N_BEAMS = 1081
ANGLE_MIN = -0.75 * math.pi
INC = 1.5 * math.pi / (N_BEAMS - 1)
LASER_BASE = np.array([0.393, 0.0, 0.0])
HALF = (0.48, 0.40)


def _laser_pose(pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * LASER_BASE[0], pose[1] + s * LASER_BASE[0], pose[2]])


def _scan(pose: np.ndarray, boxes: list[Box2D], sigma: float, rng: np.random.Generator,
          t: float) -> tuple[ScanInput, np.ndarray]:
    lp = _laser_pose(pose)
    true = cast_rays_2d(lp[:2], lp[2] + ANGLE_MIN + INC * np.arange(N_BEAMS), boxes, 10.0)
    noisy = np.where(np.isfinite(true), true + rng.normal(0.0, sigma, N_BEAMS), np.inf)
    return ScanInput(ranges_m=noisy, angle_min_rad=ANGLE_MIN, angle_increment_rad=INC,
                     range_min_m=0.06, range_max_m=10.0, stamp_s=t), lp


def _clearance(points_odom: np.ndarray, pose: np.ndarray) -> float:
    if points_odom.shape[0] == 0:
        return math.inf
    return float(np.min(rectangle_signed_distance(pose, HALF, points_odom).distance_m))


def _true_corridor_clearance(pose: np.ndarray, half_width: float) -> float:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    corners = np.array([[HALF[0], HALF[1]], [HALF[0], -HALF[1]], [-HALF[0], HALF[1]],
                        [-HALF[0], -HALF[1]]]) @ np.array([[c, s], [-s, c]]) + pose[:2]
    return min(half_width - corners[:, 1].max(), corners[:, 1].min() + half_width)


def _fusion(fp: FieldParams) -> ScanFusion:
    return ScanFusion(fp.beam_window, fp.beam_edge_m, fp.fusion_gate_m, fp.fusion_alpha,
                      fp.fusion_alpha_close)


def _fused_points(memory: ObstacleMemory, scan: ScanInput, pose: np.ndarray,
                  lp: np.ndarray, fusion: ScanFusion) -> np.ndarray:
    """What the controller hands the filter: the memory after the fused scan plus its novel hits."""
    fp = memory.params
    scan = fusion.fuse(scan, lp)
    memory.insert_scan(scan, pose, LASER_BASE)
    known, _ = memory.points(scan.stamp_s)
    novel = novel_scan_points(scan, lp, known, fp.beam_window, fp.beam_edge_m,
                              SafetyParams().novelty_margin_m)
    return np.vstack([known, novel])


@pytest.mark.parametrize("sigma", [0.04, 0.015])
def test_clearance_from_fused_points_stays_within_2cm_of_the_truth_in_a_noisy_corridor(
        sigma: float) -> None:
    # 1.10 m corridor, the base driven along it with a slight weave; the raw beams' minimum reads
    # ~10 cm short at σ = 4 cm (the defect of issue 12), the fused points may not read 2 cm short.
    rng = np.random.default_rng(7)
    half = 0.55
    walls = [Box2D((4.5, half + 0.05), (6.0, 0.1)), Box2D((4.5, -half - 0.05), (6.0, 0.1))]
    memory = ObstacleMemory(FieldParams())
    fusion = _fusion(memory.params)
    errors, raw_errors = [], []
    for k in range(400):
        pose = np.array([1.0 + 0.0075 * k, 0.02 * math.sin(0.05 * k), 0.02 * math.sin(0.03 * k)])
        scan, lp = _scan(pose, walls, sigma, rng, 0.025 * k)
        pts = _fused_points(memory, scan, pose, lp, fusion)
        truth = _true_corridor_clearance(pose, half)
        if k >= 4:  # the memory confirms a cell from its second hit
            errors.append(_clearance(pts, pose) - truth)
            r = np.asarray(scan.ranges_m)
            ok = np.isfinite(r)
            a = lp[2] + ANGLE_MIN + INC * np.flatnonzero(ok)
            raw = np.column_stack([lp[0] + r[ok] * np.cos(a), lp[1] + r[ok] * np.sin(a)])
            raw_errors.append(_clearance(raw, pose) - truth)
    e = np.array(errors)
    assert np.quantile(e, 0.001) >= -0.02  # noise does not shrink the margin ...
    assert e.max() <= 0.01  # ... nor hide the walls
    if sigma >= 0.04:
        assert np.median(raw_errors) < -0.05  # what the filter saw before: the reason for this


def test_a_thin_pole_that_appears_is_among_the_points_in_the_scan_that_first_sees_it() -> None:
    rng = np.random.default_rng(3)
    wall = [Box2D((3.0, 0.0), (0.1, 4.0))]  # a wall 2.5 m ahead of the laser
    memory = ObstacleMemory(FieldParams())
    fusion = _fusion(memory.params)
    pose = np.zeros(3)
    for k in range(10):
        scan, lp = _scan(pose, wall, 0.04, rng, 0.025 * k)
        _fused_points(memory, scan, pose, lp, fusion)
    pole = Box2D((1.2, 0.1), (0.02, 0.02))  # 2 cm pole, 0.8 m ahead of the laser
    scan, lp = _scan(pose, [*wall, pole], 0.04, rng, 0.25)
    pts = _fused_points(memory, scan, pose, lp, fusion)
    near_pole = np.hypot(pts[:, 0] - 1.2, pts[:, 1] - 0.1) < 0.05
    assert near_pole.any()
    # and its clearance is within the noise of the truth (the pole's face is 0.71 m ahead of the base)
    d = _clearance(pts, pose)
    assert d == pytest.approx(1.19 - 0.48, abs=0.03)


def test_a_box_that_appears_in_front_of_a_known_wall_is_seen_at_once_and_noise_is_not() -> None:
    rng = np.random.default_rng(11)
    wall = [Box2D((2.0, 0.0), (0.1, 4.0))]
    memory = ObstacleMemory(FieldParams())
    pose = np.zeros(3)
    novel_counts = []
    for k in range(20):
        scan, lp = _scan(pose, wall, 0.04, rng, 0.025 * k)
        memory.insert_scan(scan, pose, LASER_BASE)
        known, _ = memory.points(scan.stamp_s)
        if k >= 2:
            fp = memory.params
            novel_counts.append(novel_scan_points(scan, lp, known, fp.beam_window, fp.beam_edge_m,
                                                  SafetyParams().novelty_margin_m).shape[0])
    assert max(novel_counts) == 0  # a known wall, read with σ = 4 cm: nothing passes for new
    box = Box2D((1.5, 0.0), (0.2, 0.3))  # appears 0.3 m in front of the wall
    scan, lp = _scan(pose, [*wall, box], 0.04, rng, 0.5)
    memory.insert_scan(scan, pose, LASER_BASE)
    known, _ = memory.points(scan.stamp_s)
    fp = memory.params
    novel = novel_scan_points(scan, lp, known, fp.beam_window, fp.beam_edge_m,
                              SafetyParams().novelty_margin_m)
    assert novel.shape[0] > 20
    assert np.all(np.abs(novel[:, 0] - 1.4) < 0.05)  # on the box's face


def test_expected_range_is_the_nearest_remembered_point_within_a_cell_of_the_beam() -> None:
    lp = np.array([0.0, 0.0, 0.0])
    pts = np.array([[1.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
    exp = expected_ranges(N_BEAMS, ANGLE_MIN, INC, lp, pts)
    centre = round((0.0 - ANGLE_MIN) / INC)
    assert exp[centre] == pytest.approx(1.0)  # the nearer of the two on the beam
    spread = math.ceil(math.atan2(0.04, 1.0) / INC)
    assert np.isfinite(exp[centre + spread]) and not np.isfinite(exp[centre + spread + 2])
    k45 = round((math.pi / 4 - ANGLE_MIN) / INC)
    assert exp[k45] == pytest.approx(math.sqrt(2.0))
    assert np.isinf(exp[0]) and np.isinf(exp[-1])


def test_compiled_expected_ranges_equal_the_numpy_reference_it_replaced() -> None:
    from reference.scan_points import expected_ranges as reference

    rng = np.random.default_rng(11)
    for _ in range(30):
        n = int(rng.integers(1, 1100))
        pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
        known = pose[:2] + rng.uniform(-4.0, 4.0, (int(rng.integers(0, 400)), 2))
        known[: int(rng.integers(0, 3))] = pose[:2]  # a point at the laser itself
        inc = rng.choice([1.0, -1.0]) * 1.5 * math.pi / max(n - 1, 1)
        amin = -0.75 * math.pi if inc > 0 else 0.75 * math.pi
        np.testing.assert_array_equal(expected_ranges(n, amin, inc, pose, known),
                                      reference(n, amin, inc, pose, known))


def test_compiled_scan_fusion_equals_the_numpy_reference_it_replaced() -> None:
    from reference.scan_points import ScanFusion as Reference

    rng = np.random.default_rng(12)
    ours, ref = ScanFusion(), Reference()
    n = 1081
    lp = np.array([0.393, 0.0, 0.0])
    for k in range(40):
        r = 1.0 + np.abs(np.sin(np.linspace(0.0, 5.0, n) + 0.01 * k)) + rng.normal(0.0, 0.03, n)
        r[rng.uniform(size=n) < 0.03] = np.inf
        r[rng.uniform(size=n) < 0.01] = np.nan
        if k == 20:
            r[400:450] = 0.5  # something appears
        scan = ScanInput(ranges_m=r, angle_min_rad=-0.75 * math.pi, angle_increment_rad=1.5 * math.pi / (n - 1),
                         range_min_m=0.05, range_max_m=10.0, stamp_s=0.025 * k)
        np.testing.assert_array_equal(ours.fuse(scan, lp).ranges_m, ref.fuse(scan, lp).ranges_m)
        np.testing.assert_array_equal(ours._points_odom, ref._points_odom)
        lp = lp + np.array([0.01, rng.normal(0.0, 0.002), rng.normal(0.0, 0.01)])


@pytest.mark.parametrize("half_window", [0, 4])
def test_compiled_novel_scan_points_equal_the_numpy_reference_they_replaced(half_window: int) -> None:
    # One compiled call (session 14) instead of the numpy glue around the smoothing and the
    # expected ranges: the same points to the bit, scans with no return, NaN and out-of-range
    # beams, memories empty, sparse or dense, the laser anywhere.
    from reference.scan_points import novel_scan_points as reference

    rng = np.random.default_rng(13 + half_window)
    found = 0
    for k in range(60):
        n = int(rng.choice([1, 2, 181, 1081]))
        r = 0.3 + 3.0 * np.abs(np.sin(np.linspace(0.0, 6.0, n) + rng.uniform(0, 6))) + rng.normal(0, 0.03, n)
        r[rng.uniform(size=n) < 0.05] = np.inf
        r[rng.uniform(size=n) < 0.02] = np.nan
        r[rng.uniform(size=n) < 0.02] = 0.01  # below range_min
        if k % 10 == 0:
            r[:] = np.inf  # nothing valid
        inc = 1.5 * math.pi / max(n - 1, 1)
        scan = ScanInput(ranges_m=r, angle_min_rad=-0.75 * math.pi, angle_increment_rad=inc,
                         range_min_m=0.05, range_max_m=10.0, stamp_s=0.0)
        pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
        known = pose[:2] + rng.uniform(-3.0, 3.0, (int(rng.choice([0, 5, 300, 2000])), 2))
        ours = novel_scan_points(scan, pose, known, half_window, 0.12, 0.03)
        np.testing.assert_array_equal(ours, reference(scan, pose, known, half_window, 0.12, 0.03))
        assert ours.shape[1] == 2 and ours.dtype == np.float64
        found += ours.shape[0]
    assert found > 1000  # the scenes had novel beams
