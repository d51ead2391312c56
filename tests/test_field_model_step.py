"""The field model's step on the hot paths (one compiled call, ``model_step``; or ``query_checked``
then ``update_checked``; issue 16) gives the floats of the diagnostic calls it replaced
(``ObstacleField.query`` + ``DirectionProposal.update``, their wrenches summed as numpy arrays),
and a pose or wrench that is not finite still raises."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.errors import InputError
from loadshare.io_types import ScanInput
from loadshare.obstacles.field_model import FieldObstacleModel
from loadshare.params import FieldParams
from test_field_model_batch import BOARD_POSE_BASE, FRONT, REAR, T_BASE_BOARD_END, _scan


def _near_scan(rng: np.random.Generator, stamp_s: float) -> ScanInput:
    """A fixed surface 0.25–0.75 m from the LIDAR (so the memory confirms it), with noise."""
    n = 1081
    r = 0.25 + 0.5 * np.abs(np.sin(np.linspace(0.0, 4.0, n))) + rng.normal(0.0, 0.01, n)
    return ScanInput(ranges_m=r, angle_min_rad=-0.75 * np.pi, angle_increment_rad=1.5 * np.pi / (n - 1),
                     range_min_m=0.05, range_max_m=10.0, stamp_s=stamp_s)


def _old_step(model: FieldObstacleModel, pose: np.ndarray, wrench: np.ndarray, dt_s: float,
              board: np.ndarray | None) -> tuple[np.ndarray, bool, float, bool]:
    """``FieldObstacleModel.step`` as it was before the hot paths (and whether the proposal
    pushed)."""
    f = model.field.query(pose, dt_s, board)
    out, blocked, tangential = f.wrench_obs, False, False
    if model.params.direction_enabled:
        d = model.direction.update(pose, wrench, model._points_odom, dt_s, board)
        out, blocked = out + d.wrench_tangential, bool(d.blocked)
        tangential = bool(np.any(d.wrench_tangential != 0.0))
    return out, blocked, float(f.clearance_m), tangential


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("params", [FieldParams(), FieldParams(include_board=False),
                                    FieldParams(direction_enabled=False)])
@pytest.mark.parametrize("one_call", [True, False])
def test_the_step_on_the_hot_paths_equals_the_diagnostic_calls(seed: int, params: FieldParams,
                                                                one_call: bool) -> None:
    """``one_call``: the step's one compiled call (``model_step``, where numpy's BLAS is bound);
    otherwise the field's and the proposal's hot paths one after the other."""
    new, old = (FieldObstacleModel(params, (0.48, 0.40), 0.9144) for _ in range(2))
    if one_call and not new.field.compiled_sums:
        pytest.skip("numpy's BLAS is not bound here: the step takes the two hot paths")
    new.field.compiled_sums = one_call
    rng = np.random.default_rng(300 + seed)
    pose, t_s = np.zeros(3), 0.0
    pushed = proposed = 0
    for k in range(150):
        if k % 4 == 0:
            t_s += 0.025
            scans = [(_near_scan(rng, t_s), FRONT), (_near_scan(rng, t_s), REAR)]
            for model in (new, old):
                model.ingest_scans(scans, pose, T_BASE_BOARD_END, BOARD_POSE_BASE)
        pose = pose + np.array([0.003, 0.0, 0.0]) + rng.normal(0.0, [0.003, 0.003, 0.003])
        wrench = np.array([rng.normal(5, 10), rng.normal(0, 10), 0.0, 0.0, 0.0, rng.normal(0, 2)])
        board = None if k % 7 == 3 else BOARD_POSE_BASE + rng.normal(0.0, 0.02, 3)
        dt = float(rng.choice([0.002, 0.01, 0.02, 0.2]))
        s = new.step(pose, wrench, dt, board)
        w, blocked, clearance, tangential = _old_step(old, pose, wrench, dt, board)
        np.testing.assert_array_equal(s.wrench_obs, w)
        assert (s.blocked, s.clearance_m) == (blocked, clearance)
        np.testing.assert_array_equal(new.direction._state, old.direction._state)
        pushed += bool(np.any(w != 0.0))
        proposed += tangential
    assert pushed > 100  # the obstacles were near: the steps compared carried a force
    if params.direction_enabled and params.include_board:  # (without the board it never engages here)
        assert proposed > 0  # and the proposal pushed sideways


def test_a_pose_or_wrench_that_is_not_finite_still_raises_on_the_hot_path() -> None:
    model = FieldObstacleModel(FieldParams(), (0.48, 0.40), 0.9144)
    rng = np.random.default_rng(7)
    model.ingest_scans([(_scan(rng, 0.0), FRONT)], np.zeros(3), T_BASE_BOARD_END, BOARD_POSE_BASE)
    wrench = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="pose_odom"):
        model.step(np.array([0.0, np.nan, 0.0]), wrench, 0.01, BOARD_POSE_BASE)
    with pytest.raises(InputError, match="board_pose_base"):
        model.step(np.zeros(3), wrench, 0.01, np.array([np.inf, 0.0, 0.0]))
    with pytest.raises(InputError, match="wrench_ext_base"):
        model.step(np.zeros(3), np.array([5.0, 0.0, 0.0, 0.0, 0.0, np.nan]), 0.01, BOARD_POSE_BASE)
