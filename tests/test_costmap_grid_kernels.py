"""The compiled costmap update (:mod:`loadshare.costmap._grid_kernels`) equals its former numpy
implementation bit for bit.

``NumpyCostmap`` (tests/reference/costmap_grid_numpy.py) is the vectorised numpy implementation of
:class:`loadshare.costmap.Costmap` as it was before the per-scan steps were compiled (projection,
clipping, world-to-map, clearing, marking, footprint clearing, window shift and update bounds):
same formulas, same float32/float64 operations, whole arrays at a time. Only the inflation queue
(unchanged, and checked against costmap_2d's own queue in test_costmap.py) and the public parameter
helpers are shared. Every update must leave the same master grid, obstacle layer, origin and update
bounds in both.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from loadshare.costmap import Costmap, Observation
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams
from reference.costmap_grid_numpy import NumpyCostmap, numpy_project_scan

FLT_MAX = float(np.finfo(np.float32).max)
ANGLE_MIN = -2.356194490192345  # [rad] a 270° LIDAR, 1081 beams
INCREMENT = 0.004363323129985824  # [rad]


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
def noisy_scan(
    rng: np.random.Generator, far_m: float = 4.0, n: int = 1081, angle_min: float = ANGLE_MIN,
    increment: float = INCREMENT,
) -> ScanInput:
    """Ranges up to ``far_m`` with +Inf, NaN, −Inf and below-range_min beams mixed in."""
    r = rng.uniform(0.05, far_m, n)
    r[rng.random(n) < 0.05] = np.inf
    r[rng.random(n) < 0.02] = np.nan
    r[rng.random(n) < 0.01] = -np.inf
    r[rng.random(n) < 0.03] = 0.02
    return ScanInput(r, angle_min, increment, 0.06, 10.0, 0.0)


def assert_same_state(cm: Costmap, ref: NumpyCostmap) -> None:
    np.testing.assert_array_equal(cm.obstacle_layer, ref.layer)
    np.testing.assert_array_equal(cm.costs, ref.master)
    assert cm.origin_m.tolist() == ref.origin.tolist()
    assert cm._last_bounds.tolist() == list(ref.last_bounds)  # this update's obstacle bounds


def run_scans(
    params: CostmapParams,
    rng: np.random.Generator,
    n_updates: int,
    laser_offsets: tuple[tuple[float, float, float], ...] = ((0.393, 0.0, 0.0),),
    step: tuple[float, float, float] = (0.03, 0.01, 0.05),
    far_m: float = 4.0,
) -> Costmap:
    """Random scans from lasers at ``laser_offsets`` (base frame) on a random walk; both agree."""
    cm, ref = Costmap(params), NumpyCostmap(params)
    pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)])
    for _ in range(n_updates):
        pose = pose + np.asarray(step) * rng.normal(0.0, 1.0, 3)
        scans = []
        for bx, by, byaw in laser_offsets:
            c, s = math.cos(pose[2]), math.sin(pose[2])
            laser = (pose[0] + c * bx - s * by, pose[1] + s * bx + c * by, pose[2] + byaw)
            scans.append((noisy_scan(rng, far_m), laser))
        observations = [numpy_project_scan(scan, lp, params.inf_is_valid) for scan, lp in scans]
        for (scan, lp), expected in zip(scans, observations, strict=True):
            got = cm.project_scan(scan, lp)
            assert got.points_odom.dtype == np.float32
            np.testing.assert_array_equal(
                got.points_odom.view(np.uint32), expected.points_odom.view(np.uint32)
            )
            assert got.origin_odom.tolist() == expected.origin_odom.tolist()
        cm.update_from_scans(scans, pose)
        ref.update(tuple(pose), observations)
        assert_same_state(cm, ref)
    return cm


# --------------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_scans_on_a_random_walk_equal_the_numpy_implementation(seed: int) -> None:
    run_scans(CostmapParams(inf_is_valid=seed == 1), np.random.default_rng(seed), 40)


@pytest.mark.parametrize(
    "overrides",
    [
        {"inflation_radius_m": 0.6},  # the update box no longer covers the window
        {"raytrace_range_m": 1.1, "obstacle_range_m": 0.9},  # rays limited: hypot and scale < 1
        {"raytrace_range_m": 0.0},  # 0/0: std::min(1.0, NaN) is 1.0
        {"resolution_m": 0.05, "width_m": 4.0, "height_m": 2.6, "footprint_padding_m": 0.02},
        {"footprint_clearing_enabled": False, "inflation_radius_m": 0.0},
    ],
)
def test_other_parameters_equal_the_numpy_implementation(overrides: dict[str, Any]) -> None:
    params = CostmapParams(**overrides)
    run_scans(params, np.random.default_rng(5), 25)


def test_far_points_leaving_the_map_on_every_side_are_clipped_like_numpy() -> None:
    # a 360° laser with ranges up to 9.5 m: ray ends beyond each edge and corner of the 3 m window
    rng = np.random.default_rng(7)
    params = CostmapParams()
    cm, ref = Costmap(params), NumpyCostmap(params)
    pose = np.zeros(3)
    sides_hit = set()
    for _ in range(20):
        pose = pose + np.array([0.04, -0.03, 0.3]) * rng.normal(0.0, 1.0, 3)
        scan = noisy_scan(rng, 9.5, 1440, -math.pi, 2 * math.pi / 1440)
        lp = (float(pose[0]), float(pose[1]), float(pose[2]))
        obs = numpy_project_scan(scan, lp, False)
        pts = obs.points_odom.astype(np.float64) - pose[:2]  # the window is ±1.5 m around
        beyond = (pts[:, 0] < -2, pts[:, 1] < -2, pts[:, 0] > 2, pts[:, 1] > 2)
        sides_hit |= {side for side, m in enumerate(beyond) if m.any()}
        cm.update(pose, [obs])
        ref.update(tuple(pose), [obs])
        assert_same_state(cm, ref)
    assert sides_hit == {0, 1, 2, 3}
    assert (cm.obstacle_layer == 254).sum() > 20


def test_a_sensor_off_the_map_marks_but_does_not_clear_like_numpy() -> None:
    rng = np.random.default_rng(8)
    params = CostmapParams()
    cm, ref = Costmap(params), NumpyCostmap(params)
    pose = (0.2, -0.1, 0.4)
    hits = rng.uniform(-1.4, 1.4, (300, 2))
    for origin in ((0.0, 0.0), (2.1, 0.3), (-0.4, -2.0), (1e6, 0.0), (0.0, 0.0)):
        obs = [Observation.from_arrays(hits + rng.normal(0.0, 0.2, hits.shape), origin)]
        cm.update(pose, obs)
        ref.update(pose, obs)
        assert_same_state(cm, ref)
    # the far origins marked (within 2.5 m) without clearing: marks of several origins remain
    assert (cm.obstacle_layer == 254).sum() > 300


def test_empty_observations_and_empty_scans_equal_the_numpy_implementation() -> None:
    rng = np.random.default_rng(9)
    params = CostmapParams(inflation_radius_m=0.5)
    cm, ref = Costmap(params), NumpyCostmap(params)
    empty = np.zeros(0)
    cases = [
        noisy_scan(rng),
        ScanInput(np.full(1081, np.nan), ANGLE_MIN, INCREMENT, 0.06, 10.0, 0.0),
        ScanInput(empty, ANGLE_MIN, INCREMENT, 0.06, 10.0, 0.0),
        ScanInput(np.full(1081, -np.inf), ANGLE_MIN, INCREMENT, 0.06, 10.0, 0.0),
        noisy_scan(rng),
    ]
    for k, scan in enumerate(cases):
        pose = (0.05 * k, -0.02 * k, 0.1 * k)
        lp = (pose[0] + 0.393, pose[1], pose[2])
        obs = numpy_project_scan(scan, lp, False)
        assert cm.project_scan(scan, lp).points_odom.shape == obs.points_odom.shape
        cm.update_from_scan(scan, lp, pose)
        ref.update(pose, [obs])
        assert_same_state(cm, ref)
    for observations in ([], [Observation.from_arrays(np.zeros((0, 2)), (0.3, 0.0))]):
        cm.update((0.2, 0.0, 0.5), observations)
        ref.update((0.2, 0.0, 0.5), observations)
        assert_same_state(cm, ref)
    # nothing touched and no footprint: after the first (full) update the box is empty
    params = CostmapParams(footprint_clearing_enabled=False)
    cm, ref = Costmap(params), NumpyCostmap(params)
    hits = [Observation.from_arrays(rng.uniform(-1.4, 1.4, (50, 2)), (0.0, 0.0))]
    for observations in (hits, [], [], hits):
        cm.update((0.0, 0.0, 0.0), observations)
        ref.update((0.0, 0.0, 0.0), observations)
        assert_same_state(cm, ref)


def test_front_and_rear_lasers_in_one_update_equal_the_numpy_implementation() -> None:
    rear = (-0.393, 0.0, math.pi)
    run_scans(CostmapParams(), np.random.default_rng(10), 25, ((0.393, 0.0, 0.0), rear))
    run_scans(CostmapParams(inflation_radius_m=0.4), np.random.default_rng(11), 15,
              ((0.393, 0.1, 0.2), rear, (0.0, 0.3, math.pi / 2)))


def test_clearing_only_endpoints_equal_the_numpy_implementation() -> None:
    rng = np.random.default_rng(12)
    params = CostmapParams()
    cm, ref = Costmap(params), NumpyCostmap(params)
    for k in range(15):
        pose = (0.02 * k, 0.01 * k, 0.07 * k)
        origin = (pose[0] + 0.3, pose[1] - 0.1)
        hits = rng.uniform(-1.6, 1.6, (int(rng.integers(0, 200)), 2))
        clear = rng.uniform(-3.0, 3.0, (int(rng.integers(0, 400)), 2))  # many off the map
        cm.update_from_points(pose, hits, origin, clear_endpoints_odom=clear)
        ref.update(pose, [
            Observation.from_arrays(hits, origin),
            Observation.from_arrays(clear, origin, marking=False),
        ])
        assert_same_state(cm, ref)


def test_points_on_cell_and_map_edges_truncate_like_numpy() -> None:
    # ends exactly on grid lines, on the window's edges and a hair inside or outside them
    params = CostmapParams(footprint_clearing_enabled=False)
    cm, ref = Costmap(params), NumpyCostmap(params)
    pose = (0.0, 0.0, 0.0)
    cm.update(pose, [])
    ref.update(pose, [])
    x_lo, y_lo = (float(v) for v in ref.origin)
    x_hi, y_hi = x_lo + 3.0, y_lo + 3.0
    k = np.arange(0, 101, 5)
    edges = np.concatenate([x_lo + k * 0.03, [x_lo, x_hi, x_hi - 0.001, x_lo - 1e-9, x_hi + 1e-9]])
    xs, ys = np.meshgrid(edges, np.concatenate([edges - x_lo + y_lo, [y_hi, y_lo]]))
    points = np.column_stack([xs.ravel(), ys.ravel()])
    for origin in ((0.0, 0.0), (x_lo, y_lo), (x_hi - 0.001, 0.2), (x_lo + 1.5, y_hi - 1e-12)):
        obs = [Observation.from_arrays(points, origin), Observation.from_arrays(
            points[::-1] * 1.7, origin, marking=False)]
        cm.update(pose, obs)
        ref.update(pose, obs)
        assert_same_state(cm, ref)


def test_jumps_larger_than_the_window_free_it_like_numpy() -> None:
    rng = np.random.default_rng(13)
    params = CostmapParams()
    cm, ref = Costmap(params), NumpyCostmap(params)
    for pose in ((0.0, 0.0, 0.0), (0.5, -0.4, 0.1), (4.0, 0.1, 0.2), (4.1, -3.5, 0.3),
                 (-20.0, 7.0, 0.0), (-20.6, 7.9, 1.0), (-19.0, 6.5, -2.0)):
        lp = (pose[0] + 0.393 * math.cos(pose[2]), pose[1] + 0.393 * math.sin(pose[2]), pose[2])
        scan = noisy_scan(rng)
        cm.update_from_scan(scan, lp, pose)
        ref.update(pose, [numpy_project_scan(scan, lp, False)])
        assert_same_state(cm, ref)


def test_float64_observations_built_directly_are_used_in_double_like_numpy() -> None:
    rng = np.random.default_rng(14)
    params = CostmapParams()
    cm, ref = Costmap(params), NumpyCostmap(params)
    for k in range(4):
        pts: np.ndarray = rng.uniform(-1.8, 1.8, (400, 2))[:, ::-1]  # float64, not contiguous
        obs = [Observation(pts, np.array([0.1 * k, 0.0]))]
        cm.update((0.0, 0.1 * k, 0.0), obs)
        ref.update((0.0, 0.1 * k, 0.0), obs)
        assert_same_state(cm, ref)
