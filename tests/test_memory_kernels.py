"""The compiled obstacle memory (issue 16) equals the numpy memory it replaced (tests/reference), to the bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from loadshare.io_types import ScanInput
from loadshare.obstacles.memory import ObstacleMemory, smooth_ranges
from loadshare.params import FieldParams
from reference.obstacle_memory import ObstacleMemory as ReferenceMemory
from reference.obstacle_memory import smooth_ranges as reference_smooth_ranges


@pytest.mark.parametrize("half_window", [1, 2, 3, 4, 7, 20, 50])
def test_compiled_smoothing_equals_the_numpy_reference(half_window: int) -> None:
    rng = np.random.default_rng(half_window)
    for _ in range(20):
        n = int(rng.integers(1, 1100))
        r = rng.uniform(0.05, 8.0, n) + np.repeat(rng.uniform(-1, 1, n // 10 + 1), 10)[:n]
        r[rng.uniform(size=n) < 0.05] = np.inf
        r[rng.uniform(size=n) < 0.02] = np.nan
        valid = np.isfinite(r) & (r > 0.1) & (rng.uniform(size=n) > 0.05)
        edge = rng.uniform(0.02, 0.3)
        np.testing.assert_array_equal(smooth_ranges(r, valid, half_window, edge),
                                      reference_smooth_ranges(r, valid, half_window, edge))


def _scan(rng: np.random.Generator, stamp: float) -> ScanInput:
    n = 1081
    r = 1.0 + 2.0 * np.abs(np.sin(np.linspace(0, 6, n) + rng.uniform())) + rng.normal(0, 0.03, n)
    r[rng.uniform(size=n) < 0.03] = np.inf
    return ScanInput(ranges_m=r, angle_min_rad=-0.75 * math.pi, angle_increment_rad=1.5 * math.pi / (n - 1),
                     range_min_m=0.05, range_max_m=10.0, stamp_s=stamp)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_memory_equals_the_numpy_reference_over_a_drive(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = FieldParams()
    ours, ref = ObstacleMemory(params), ReferenceMemory(params)
    pose = np.zeros(3)
    laser = np.array([0.393, 0.0, 0.0])
    for k in range(30):
        scan = _scan(rng, 0.025 * k)
        human = None if k % 4 == 0 else pose[:2] + rng.uniform(-1.5, 1.5, 2)
        assert ours.insert_scan(scan, pose, laser, human) == ref.insert_scan(scan, pose, laser, human)
        for name in ("_occ", "_evidence", "_pt", "_count", "_t_hit", "_t_seen"):
            np.testing.assert_array_equal(getattr(ours, name), getattr(ref, name), err_msg=name)
        pa, ca = ours.points(0.025 * k + 0.3)
        pb, cb = ref.points(0.025 * k + 0.3)
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(ca, cb)
        if k % 5 == 4:  # much later: some cells are forgotten (issue 16: a compiled loop)
            late = 0.025 * k + rng.uniform(40.0, 80.0)  # memory_decay_s 20, min confidence 0.05
            pa, ca = ours.points(late)
            pb, cb = ref.points(late)
            np.testing.assert_array_equal(pa, pb)
            np.testing.assert_array_equal(ca, cb)
            for name in ("_occ", "_evidence", "_count"):
                np.testing.assert_array_equal(getattr(ours, name), getattr(ref, name), err_msg=name)
        for _ in range(3):
            twist = rng.uniform(-1.0, 1.0, 3)
            t = 0.025 * k + rng.uniform(0.0, 3.0)
            assert ours.speed_cap_mps(pose, twist, t) == ref.speed_cap_mps(pose, twist, t)
            for never in (False, True):
                assert (ours.unknown_fraction(pose, twist[:2], t, never)
                        == ref.unknown_fraction(pose, twist[:2], t, never))
        pose = pose + np.array([rng.uniform(0.0, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2)])



@pytest.mark.parametrize("speeds", [(None, None), (0.3, 0.5), (1.2, 0.2), (0.2, 1.5)])
def test_the_compiled_speed_cap_equals_the_reference_everywhere(
    speeds: tuple[float | None, float | None],
) -> None:
    """``speed_cap_mps`` is one compiled call (issue 16): the reference's caps, to the bit, for
    twists of every size (below, at and above the 1e-4 m/s threshold; zero; non-finite; a long
    twist), poses all around the memory, times before and after ``free_memory_s``, caps below and
    above the top speed (a never-seen cap above the unknown one cannot bind) and a zero
    lookahead."""
    unknown, never = speeds
    params = FieldParams()
    if unknown is not None:
        params = dataclasses.replace(params, unknown_speed_mps=unknown, never_seen_speed_mps=never)
    rng = np.random.default_rng(17)
    checked = 0
    for lookahead in (params.unknown_lookahead_m, 0.0):
        p = dataclasses.replace(params, unknown_lookahead_m=lookahead)
        ours, ref = ObstacleMemory(p), ReferenceMemory(p)
        laser = np.array([0.393, 0.0, 0.0])
        for k in range(4):
            scan = _scan(rng, 0.025 * k)
            ours.insert_scan(scan, np.zeros(3), laser, None)
            ref.insert_scan(scan, np.zeros(3), laser, None)
        for _ in range(400):
            pose = np.array([*rng.uniform(-3.0, 3.0, 2), rng.uniform(-math.pi, math.pi)])
            size = rng.choice([0.0, 1e-4, 0.99e-4, 1.01e-4, 0.05, 0.5, 30.0])
            angle = rng.uniform(-math.pi, math.pi)
            twist = np.array([size * math.cos(angle), size * math.sin(angle), rng.normal()])
            if rng.uniform() < 0.05:
                twist[int(rng.integers(0, 2))] = rng.choice([np.nan, np.inf])
            t = float(rng.uniform(0.0, 2.0 * p.free_memory_s))
            top = float(rng.choice([1.1, 0.4, 2.0]))
            cap = ours.speed_cap_mps(pose, twist, t, top)
            assert cap == ref.speed_cap_mps(pose, twist, t, top), (pose, twist, t, top)
            checked += cap < top
    assert checked > 50  # caps that bound were compared, not only the top speed


def test_the_cap_law_compiled_and_as_python_is_one_law() -> None:
    """The yaw-rate cap runs the cap law's steps as Python (``py_func``), the planar cap compiled:
    the same results to the bit, on random speeds, floors and shares (0 to 1, and beyond one
    half, where the cap is its floor)."""
    from loadshare.obstacles._memory_kernels import cap_can_bind, capped

    rng = np.random.default_rng(23)
    for _ in range(5000):
        top, floor, cap = (float(v) for v in rng.uniform(0.0, 2.0, 3))
        share = float(rng.choice([rng.uniform(0.0, 1.0), 0.0, 0.5, 1.0]))
        speed, unknown = (float(v) for v in rng.uniform(0.0, 2.0, 2))
        never = bool(rng.uniform() < 0.5)
        assert capped(cap, top, floor, share) == capped.py_func(cap, top, floor, share)
        assert (cap_can_bind(top, floor, speed, never, unknown)
                == cap_can_bind.py_func(top, floor, speed, never, unknown))


def test_the_turning_sweep_equals_its_numpy_form() -> None:
    # unknown_fraction_turning puts the turned outline in odom with a compiled transform (issue 16):
    # the same shares as the numpy product it replaced, on a memory that has seen a few scans
    rng = np.random.default_rng(5)
    memory = ObstacleMemory(FieldParams())
    laser = np.array([0.393, 0.0, 0.0])
    for k in range(6):
        memory.insert_scan(_scan(rng, 0.025 * k), np.zeros(3), laser, None)
    checked = 0
    for _ in range(60):
        pose = np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-math.pi, math.pi)])
        w = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 1.0))
        t = float(rng.uniform(0.0, 3.0))
        cand, quadrant, n = memory._turn_sweep(math.copysign(1.0, w))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        xy = pose[:2] + cand @ np.array([[c, s], [-s, c]])
        for never in (False, True):
            unknown = memory.is_never_seen(xy) if never else ~memory.is_known(xy, t)
            k_q = np.bincount(quadrant, weights=unknown.astype(np.float64), minlength=4)
            expected = float(np.max(k_q[n > 0] / n[n > 0]))
            assert memory.unknown_fraction_turning(pose, w, t, never) == expected
            checked += 0.0 < expected < 1.0
    assert checked > 10  # shares strictly between 0 and 1 were compared


@pytest.mark.parametrize("half_window", [1, 4, 9])
def test_the_sliding_window_smoothing_equals_the_numpy_reference_with_many_ties(half_window: int) -> None:
    # The compiled smoothing keeps the window sorted as it slides (session 14); ranges on a 5 cm
    # grid make most windows hold equal values, which must leave in the order they came.
    rng = np.random.default_rng(40 + half_window)
    for _ in range(30):
        n = int(rng.integers(1, 1100))
        r = np.round(rng.uniform(0.05, 3.0, n), 1) + np.repeat(rng.choice([0.0, 0.05], n // 7 + 1), 7)[:n]
        r[rng.uniform(size=n) < 0.05] = np.inf
        r[rng.uniform(size=n) < 0.02] = np.nan
        valid = np.isfinite(r) & (rng.uniform(size=n) > 0.1)
        edge = float(rng.choice([0.0, 0.05, 0.12]))
        ours = smooth_ranges(r, valid, half_window, edge)
        np.testing.assert_array_equal(ours, reference_smooth_ranges(r, valid, half_window, edge))
        assert np.sum(ours[valid] != r[valid]) > 0 or n < 3 or edge == 0.0  # it smoothed something
