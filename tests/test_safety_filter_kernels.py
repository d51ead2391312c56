"""The compiled point gathering, rows, QP set-up and verification of the safety filter (issues 12 and
16) equal the numpy code they replaced (tests/reference), to the bit, on seeded random closed loops
and random scenes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from loadshare.params import LimitsParams, SafetyParams
from loadshare.safety import _daqp_binding
from loadshare.safety._filter_kernels import body_points
from loadshare.safety.backup import backup_clearance, brake_once
from loadshare.safety.filter import BodyRectangle, SafetyFilter
from loadshare.safety.limits import limit_base_twist, limited_base_twist
from loadshare.synthetic import Box2D, cast_rays_2d
from reference.safety_backup import backup_clearance as reference_backup_clearance
from reference.safety_backup import brake_once as reference_brake_once
from reference.safety_filter import BodyRectangle as ReferenceBody
from reference.safety_filter import SafetyFilter as ReferenceFilter
from reference.safety_filter import decimate as reference_decimate

LASER_XY = np.array([0.393, 0.0])


def scan_points(pose: np.ndarray, boxes: list[Box2D], beams: int) -> np.ndarray:
    """Hits of a 270° front LIDAR at ``pose`` in base_link coordinates (exact ray casting)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    origin = pose[:2] + np.array([[c, -s], [s, c]]) @ LASER_XY
    angles = np.deg2rad(-135.0) + np.arange(beams) * np.deg2rad(270.0) / (beams - 1)
    r = cast_rays_2d(origin, pose[2] + angles, boxes, 10.0)
    hit = np.isfinite(r)
    return LASER_XY + np.column_stack([r[hit] * np.cos(angles[hit]), r[hit] * np.sin(angles[hit])])


def _bodies(rng: np.random.Generator) -> tuple[tuple[BodyRectangle, ...], tuple[ReferenceBody, ...]]:
    board = dict(half_extents_m=(0.457, 0.05), center_xy_m=(rng.uniform(0.8, 1.2), rng.uniform(-0.2, 0.2)),
                 yaw_rad=rng.uniform(-0.3, 0.3), above_what_is_inside=True)
    arm = dict(half_extents_m=(0.3, 0.08), center_xy_m=(0.5, rng.uniform(-0.1, 0.1)), yaw_rad=rng.uniform(-0.2, 0.2))
    return (BodyRectangle(**board), BodyRectangle(**arm)), (ReferenceBody(**board), ReferenceBody(**arm))


@pytest.mark.parametrize("seed", range(8))
def test_compiled_filter_equals_the_numpy_reference_in_random_closed_loops(seed: int) -> None:
    rng = np.random.default_rng(seed)
    boxes = [Box2D((rng.uniform(0.9, 2.5), rng.uniform(-1.5, 1.5)), (rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4)))
             for _ in range(4)] + [Box2D((0.0, rng.uniform(0.7, 1.2)), (6.0, 0.1)),
                                   Box2D((0.0, -rng.uniform(0.7, 1.2)), (6.0, 0.1))]
    ours, ref = SafetyFilter(SafetyParams(), LimitsParams()), ReferenceFilter(SafetyParams(), LimitsParams())
    twist = np.array([rng.uniform(0.0, 1.1), rng.uniform(-0.3, 0.3), rng.uniform(-1.5, 1.5)])
    pose, prev = np.zeros(3), np.zeros(3)
    for step in range(60):
        if step % 20 == 10:
            a, b = _bodies(rng)
            ours.set_extra_bodies(a)
            ref.set_extra_bodies(b)
        pts = scan_points(pose, boxes, beams=int(rng.choice([181, 541, 1081])))
        if step % 9 == 4:
            pts = np.vstack([pts, rng.uniform(-0.3, 0.3, (5, 2)), [[np.nan, 1.0]]])  # artefacts, non-finite
        r_ours = ours.filter(twist, pts, 0.01, None if step == 0 else prev)
        r_ref = ref.filter(twist, pts, 0.01, None if step == 0 else prev)
        for f in dataclasses.fields(r_ours):
            np.testing.assert_array_equal(getattr(r_ours, f.name), getattr(r_ref, f.name), err_msg=f.name)
        u = r_ours.twist_base
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + 0.01 * np.array([c * u[0] - s * u[1], s * u[0] + c * u[1], u[2]])
        prev = u


def test_disabled_compiled_filter_reports_the_references_clearance() -> None:
    rng = np.random.default_rng(3)
    params = SafetyParams(enabled=False)
    ours, ref = SafetyFilter(params, LimitsParams()), ReferenceFilter(params, LimitsParams())
    for _ in range(10):
        pts = rng.uniform(-2.0, 2.0, (int(rng.integers(0, 300)), 2))
        twist = rng.uniform(-1.0, 1.0, 3)
        assert ours.filter(twist, pts, 0.01).min_clearance_m == ref.filter(twist, pts, 0.01).min_clearance_m


@pytest.mark.parametrize("seed", range(6))
def test_compiled_backup_clearance_equals_the_numpy_reference(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for _ in range(40):
        pts = rng.uniform(-2.5, 2.5, (int(rng.integers(0, 400)), 2))
        twist = np.array([rng.uniform(-1.1, 1.1), rng.uniform(-1.1, 1.1), rng.uniform(-1.5, 1.5)])
        if rng.uniform() < 0.2:
            twist[:2] = 0.0
        half = (rng.uniform(0.1, 0.5), rng.uniform(0.05, 0.4))
        centre = (0.0, 0.0) if rng.uniform() < 0.5 else (rng.uniform(-0.5, 1.0), rng.uniform(-0.3, 0.3))
        yaw = 0.0 if rng.uniform() < 0.5 else rng.uniform(-0.5, 0.5)
        threshold = None if rng.uniform() < 0.3 else rng.uniform(0.0, 0.1)
        args = (twist, pts, half, 0.01, 0.02, rng.uniform(0.5, 2.0), rng.uniform(1.0, 4.0), centre, yaw, threshold)
        assert backup_clearance(*args) == reference_backup_clearance(*args)


def test_projection_with_compiled_inputs_equals_the_numpy_glue_it_replaced() -> None:
    from loadshare.safety.qp import project_onto_polyhedron
    from reference.qp_daqp_numpy import project_onto_polyhedron as reference

    rng = np.random.default_rng(21)
    for _ in range(400):  # sizes repeat, so the cached fixed inputs are reused after active solves
        n, m = int(rng.choice([3, 4])), int(rng.integers(1, 40))
        A = rng.normal(size=(m, n))
        A[rng.uniform(size=m) < 0.1] = 0.0  # zero rows: skipped, or infeasible when b < 0
        b = rng.uniform(-0.2, 1.0, m)
        z0 = rng.normal(size=n) * 2.0
        ours, ref = project_onto_polyhedron(z0, A, b), reference(z0, A, b)
        for f in dataclasses.fields(ours):
            np.testing.assert_array_equal(getattr(ours, f.name), getattr(ref, f.name), err_msg=f.name)


def _assert_same_result(ours: object, ref: object) -> None:
    for f in dataclasses.fields(ours):  # type: ignore[arg-type]
        np.testing.assert_array_equal(getattr(ours, f.name), getattr(ref, f.name), err_msg=f.name)
    assert ours.status_code == ref.status_code  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", range(6))
def test_compiled_filter_equals_the_numpy_reference_on_random_scenes(seed: int) -> None:
    # Random point clouds (uniform, clustered near the bodies, scans), requests (some non-finite),
    # periods, previous twists (or none), extra bodies and parameters: every field and the status
    # code to the bit.
    rng = np.random.default_rng(1000 + seed)
    for scene in range(30):
        params = SafetyParams(delay_s=float(rng.choice([0.0, 0.02, 0.05])),
                              yaw_budget_fraction=float(rng.uniform(0.1, 0.9)),
                              yaw_weight_m=float(rng.uniform(0.2, 1.0)))
        ours, ref = SafetyFilter(params, LimitsParams()), ReferenceFilter(params, LimitsParams())
        if rng.uniform() < 0.6:
            a, b = _bodies(rng)
            k = int(rng.integers(1, 3))
            ours.set_extra_bodies(a[:k])
            ref.set_extra_bodies(b[:k])
        kind = scene % 3
        if kind == 0:
            pts = rng.uniform(-2.5, 2.5, (int(rng.integers(0, 1500)), 2))
        elif kind == 1:
            centre = rng.uniform(-1.2, 1.2, 2)
            pts = centre + rng.normal(scale=rng.uniform(0.01, 0.3), size=(int(rng.integers(1, 1200)), 2))
        else:
            boxes = [Box2D((rng.uniform(-2.0, 2.5), rng.uniform(-1.5, 1.5)),
                           (rng.uniform(0.02, 0.5), rng.uniform(0.02, 0.5))) for _ in range(5)]
            pts = scan_points(np.zeros(3), boxes, beams=int(rng.choice([181, 1081])))
        if rng.uniform() < 0.2:  # non-finite rows anywhere: ignored
            bad = np.array([[np.inf, 0.0], [1.0, -np.inf], [np.nan, np.nan], [0.3, np.nan]])
            pts = np.insert(pts, rng.integers(0, pts.shape[0] + 1, 4), bad, axis=0)
        twist = np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-2.0, 2.0)])
        if rng.uniform() < 0.05:
            twist[int(rng.integers(0, 3))] = np.nan
        prev = (None if rng.uniform() < 0.25
                else np.nan_to_num(twist) * rng.uniform(0.0, 1.0) + rng.normal(scale=0.05, size=3))
        dt = float(rng.choice([0.002, 0.01, 0.02, 0.05]))
        _assert_same_result(ours.filter(twist, pts, dt, prev), ref.filter(twist, pts, dt, prev))


@pytest.mark.parametrize("seed", range(4))
def test_compiled_decimation_equals_np_unique(seed: int) -> None:
    # The cells of the first kept point per cell (by a hash table and comparisons instead of an
    # argsort and log2) are those of the numpy reference, including clearances at the level bounds.
    rng = np.random.default_rng(2000 + seed)
    for _ in range(30):
        n = int(rng.integers(65, 2000))
        pts = rng.uniform(-3.0, 3.0, (n, 2)) * rng.choice([0.05, 1.0])
        local = pts if rng.uniform() < 0.5 else pts - rng.uniform(-0.5, 0.5, 2)
        hx, hy = rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.5)
        clearance, P, L, D = body_points(np.ascontiguousarray(pts), np.ascontiguousarray(local),
                                         hx, hy, -0.05, 10.0, 64, 0.01)
        qx, qy = np.abs(local[:, 0]) - hx, np.abs(local[:, 1]) - hy
        d = np.sqrt(np.maximum(qx, 0.0) ** 2 + np.maximum(qy, 0.0) ** 2) + np.minimum(np.maximum(qx, qy), 0.0)
        real = d > -0.05
        first = reference_decimate(pts[real], d[real])
        keep = np.arange(int(real.sum())) if first is None else first
        np.testing.assert_array_equal(P, pts[real][keep])
        np.testing.assert_array_equal(L, local[real][keep])
        np.testing.assert_array_equal(D, d[real][keep])
        assert clearance == (d[real].min() if real.any() else math.inf)
    for level_bound in (0.2, 0.4, 0.8):  # clearances a few ulps either side of the cell-size steps
        d = np.array([np.nextafter(level_bound, 0.0), level_bound, np.nextafter(level_bound, 1.0)] * 40)
        x = max(float(d[0]), 1e-9) / 0.2
        assert math.floor(math.log2(x)) + 1 == (0 if x < 1.0 else 1 if x < 2.0 else 2 if x < 4.0 else 3)


def test_plain_float_brake_once_and_base_limits_equal_the_numpy_code() -> None:
    # brake_once in plain floats equals its numpy version (reference/safety_backup.py), and the
    # filter's limited_base_twist equals limit_base_twist's checked value, to the bit.
    rng = np.random.default_rng(31)
    limits = LimitsParams()
    for _ in range(20000):
        twist = rng.normal(scale=rng.choice([0.01, 0.5, 2.0]), size=3)
        if rng.uniform() < 0.1:
            twist[int(rng.integers(0, 3))] = 0.0
        prev = rng.normal(scale=rng.choice([0.01, 0.5, 2.0]), size=3)
        dt = float(rng.choice([0.002, 0.01, 0.05, rng.uniform(0.0, 0.1)]))
        decel, yaw_decel = rng.uniform(0.1, 3.0), rng.uniform(0.1, 4.0)
        np.testing.assert_array_equal(brake_once(twist, dt, decel, yaw_decel),
                                      reference_brake_once(twist, dt, decel, yaw_decel))
        np.testing.assert_array_equal(limited_base_twist(twist, prev, dt, limits),
                                      limit_base_twist(twist, prev, dt, limits).value)


def test_the_qp_inputs_in_one_call_equal_the_numpy_glue_they_replaced() -> None:
    # SafetyFilter._solve's inputs: the hard rows, A @ prev and qp_inputs, before and after issue 16
    from loadshare.safety import filter as fm
    from loadshare.safety._filter_kernels import hard_bounds, qp_inputs, solve_inputs

    flt = SafetyFilter(SafetyParams(), LimitsParams())
    lim = flt.limits
    rng = np.random.default_rng(31)
    for _ in range(300):
        m = int(rng.integers(1, 30))
        A = rng.normal(size=(m, 3))
        A[rng.uniform(size=m) < 0.3, 2] = 0.0  # linear rows (their brake is a·dt)
        b = rng.uniform(-0.2, 1.0, m)
        u_ref = rng.uniform(-1.0, 1.0, 3)
        dt = float(rng.choice([0.002, 0.01, 0.02]))
        prev = None if rng.uniform() < 0.2 else rng.uniform(-1.0, 1.0, 3)
        # the numpy glue of session 9
        if prev is None:
            A_hard, b_hard = fm._POLY_ROWS, flt._b_speed
        else:
            A_hard = fm._HARD_ROWS
            b_hard = hard_bounds(fm._POLY_NORMALS @ prev[:2], prev[2],
                                 lim.base_speed_mps * fm._COS_POLY,
                                 lim.base_accel_mps2 * dt * fm._COS_POLY,
                                 lim.base_yaw_accel_radps2 * dt)
        expected = qp_inputs(A, b, b if prev is None else A @ prev, prev is not None, A_hard,
                             b_hard, flt._W, u_ref, flt._alpha * dt, flt._a * dt)
        for x, y in zip(flt._hard_rows(prev, dt), (A_hard, b_hard), strict=True):
            np.testing.assert_array_equal(x, y)
        got = solve_inputs(A, b, fm._ZERO3 if prev is None else prev, prev is not None,
                           *flt._hard_inputs(dt), flt._W, u_ref, flt._alpha * dt, flt._a * dt)
        for x, y in zip(got, expected, strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("one_call", [True, False], ids=["one call", "daqp.solve between"])
@pytest.mark.parametrize("seed", range(4))
def test_the_two_compiled_calls_equal_the_python_path_they_replace(
    seed: int, one_call: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # From a previous command, filter_checked runs filter_prepare, daqp and filter_finish
    # (_filter_step_kernels): in one compiled call where daqp's C solver is bound (filter_step),
    # else two around daqp.solve. The Python path it replaced (_filter_in_python, still the path of
    # the first cycle and of the cases the compiled calls leave to it) gives every field to the bit.
    # The scenes put points in front of fast requests so that most calls are changed (mostly by the QP); some need a
    # second re-choice or the least-violation QP, which the compiled calls hand back (None).
    if one_call and not _daqp_binding.AVAILABLE:
        pytest.skip("daqp's C solver is not bound here")
    monkeypatch.setattr(_daqp_binding, "AVAILABLE", one_call)
    rng = np.random.default_rng(2000 + seed)
    outcomes = {"untouched": 0, "changed": 0, "handed back": 0}
    for scene in range(60):
        params = SafetyParams(delay_s=float(rng.choice([0.0, 0.02, 0.05])),
                              yaw_budget_fraction=float(rng.uniform(0.1, 0.9)),
                              yaw_weight_m=float(rng.uniform(0.2, 1.0)))
        filt = SafetyFilter(params, LimitsParams())
        if rng.uniform() < 0.6:
            a, _ = _bodies(rng)
            filt.set_extra_bodies(a[:int(rng.integers(1, 3))])
        centre = rng.uniform(-1.2, 1.2, 2)
        pts = centre + rng.normal(scale=rng.uniform(0.01, 0.4), size=(int(rng.integers(1, 800)), 2))
        if scene % 4 == 0:
            boxes = [Box2D((rng.uniform(0.6, 2.0), rng.uniform(-1.0, 1.0)),
                           (rng.uniform(0.02, 0.4), rng.uniform(0.02, 0.4))) for _ in range(4)]
            pts = scan_points(np.zeros(3), boxes, beams=int(rng.choice([181, 1081])))
        if rng.uniform() < 0.2:
            pts = np.vstack([pts, [[np.nan, 1.0], [np.inf, 0.0]]])
        pts = np.ascontiguousarray(pts, dtype=np.float64)
        twist = np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-2.0, 2.0)])
        prev = twist * rng.uniform(0.0, 1.0) + rng.normal(scale=0.1, size=3)
        dt = float(rng.choice([0.002, 0.01, 0.02, 0.05]))
        compiled = filt._filter_from_prev(twist, pts, dt, prev)
        python = filt._filter_in_python(twist, pts, dt, prev)
        if compiled is None:
            outcomes["handed back"] += 1
            continue
        outcomes["changed" if python.reduction > 0.0 else "untouched"] += 1
        _assert_same_result(compiled, python)
        assert compiled.twist_base is not compiled.twist_requested
    assert outcomes["changed"] >= 10 and outcomes["untouched"] >= 3 and outcomes["handed back"] >= 1
