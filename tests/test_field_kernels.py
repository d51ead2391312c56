"""The compiled field (issue 16) equals the numpy field it replaced (tests/reference).

To rounding: the one rectangle signed distance (``loadshare.footprint.rectangle_sd_local``, issue 15)
takes ``sqrt(qx² + qy²)`` beyond a corner where the old field took ``np.hypot``, which differ by at
most one unit in the last place; everything else is the same arithmetic in the same order (with
``hypot`` in its place the two agree to the bit).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from loadshare import _numpy_blas
from loadshare.obstacles._field_kernels import field_step
from loadshare.obstacles.field import ObstacleField
from loadshare.params import FieldParams
from reference.field_query import ObstacleField as ReferenceField


def _scene(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)])
    # points around the robot, some inside the footprint and the board, some beyond the cutoff
    pts = pose[:2] + rng.uniform(-1.6, 1.6, size=(n, 2))
    conf = rng.uniform(0.0, 1.0, n)
    conf[rng.uniform(size=n) < 0.5] = 1.0
    pts[rng.uniform(size=n) < 0.03, int(rng.integers(0, 2))] = np.nan  # dropped, as a NaN confidence
    conf[rng.uniform(size=n) < 0.03] = np.nan
    conf[rng.uniform(size=n) < 0.03] = 1.5  # clipped to 1
    board = np.array([rng.uniform(0.3, 0.7), rng.uniform(-0.2, 0.2), rng.uniform(-0.5, 0.5)])
    return pose, pts, conf, board


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("overrides", [{}, {"include_board": False}, {"barrier_exponent": 3.0},
                                       {"barrier_exponent": 1.5, "temperature_m": 0.05},
                                       {"lowpass_cutoff_hz": 0.0}])
def test_compiled_field_equals_the_numpy_reference_to_the_bit(seed: int, overrides: dict) -> None:
    rng = np.random.default_rng(seed)
    params = dataclasses.replace(FieldParams(), **overrides)
    ours, ref = ObstacleField(params), ReferenceField(params)
    for step in range(20):
        if step % 5 == 0:
            pose, pts, conf, board = _scene(rng, int(rng.integers(0, 200)))
            assert ours.update(pts, pose, conf, board) == ref.update(pts, pose, conf, board)
            np.testing.assert_array_equal(ours.points_odom, ref.points_odom)
        pose = pose + rng.normal(0.0, 0.02, 3)
        with_board = None if step % 7 == 3 else board
        a, b = ours.query(pose, 0.01, with_board), ref.query(pose, 0.01, with_board)
        for f in dataclasses.fields(a):
            np.testing.assert_allclose(getattr(a, f.name), getattr(b, f.name), rtol=1e-12, atol=1e-12,
                                       err_msg=f.name)
        ua, ga = ours.potential_and_gradient(pose, with_board)
        ub, gb = ref.potential_and_gradient(pose, with_board)
        assert ua == pytest.approx(ub, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(ga, gb, rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(not _numpy_blas.AVAILABLE, reason="numpy's BLAS is not bound here")
@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_sums_equal_numpys_sums_to_the_bit(seed: int) -> None:
    """``field_potential`` (the sums in the compiled call, by numpy's own BLAS functions) against
    ``_numpy_sums`` (numpy) on the same terms: every output equal to the bit, over scenes with up
    to a few hundred pairs (the dot products are then the BLAS microkernel's); and the control
    step's compiled field call (``field_step``) against ``query`` with its filter."""
    rng = np.random.default_rng(100 + seed)
    params = dataclasses.replace(FieldParams(), influence_m=0.6)  # many pairs within the cutoff
    compiled, summed, checked = ObstacleField(params), ObstacleField(params), ObstacleField(params)
    summed.compiled_sums = False
    assert compiled.compiled_sums and checked.compiled_sums
    pairs = []
    for step in range(60):
        if step % 6 == 0:
            pose, pts, conf, board = _scene(rng, 0 if step == 30 else int(rng.integers(0, 700)))
            for field in (compiled, summed, checked):
                field.update(pts, pose, conf, board)
        pose = pose + rng.normal(0.0, 0.02, 3)
        with_board = None if step % 7 == 3 else board
        a, b = compiled._evaluate(pose, with_board), summed._evaluate(pose, with_board)
        assert a[0] == b[0] and a[2:] == b[2:]
        np.testing.assert_array_equal(a[1], b[1])
        pairs.append(a[4])
        dt = float(rng.choice([0.002, 0.01, 0.2, np.nan]))
        qa, qb = compiled.query(pose, dt, with_board), summed.query(pose, dt, with_board)
        for f in dataclasses.fields(qa):
            np.testing.assert_array_equal(getattr(qa, f.name), getattr(qb, f.name), err_msg=f.name)
        # the control step's compiled field call (field_step): the same filtered wrench and clearance
        bx, by, byaw = (0.0, 0.0, 0.0) if with_board is None else with_board.tolist()
        clear_base, clear_board = field_step(
            checked._base_pts, checked._base_extra, checked._board_pts, checked._board_extra,
            checked._consts, checked._filt, *pose.tolist(), with_board is not None, bx, by, byaw,
            dt)
        assert checked._filt[3:].tolist() == qb.wrench_obs.tolist()
        assert min(clear_base, clear_board) == qb.clearance_m
    assert sum(k >= 32 for k in pairs) >= 20 and 0 in pairs
