"""Two LIDARs' scans of one cycle fused in one pass (issue 16) leave the field model exactly where
one update per scan leaves it (the path kept as :meth:`FieldObstacleModel.ingest_scan`)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from loadshare.io_types import ScanInput
from loadshare.obstacles.field_model import FieldObstacleModel
from loadshare.obstacles.human_mask import human_position_odom
from loadshare.params import FieldParams

FRONT = np.array([0.6, 0.0, 0.0])  # (x, y, yaw) of the LIDARs in base_link
REAR = np.array([-0.6, 0.0, math.pi])
T_BASE_BOARD_END = np.eye(4)
T_BASE_BOARD_END[:3, 3] = (1.9, 0.05, 0.0)
BOARD_POSE_BASE = np.array([1.0, 0.0, 0.0])


def _scan(rng: np.random.Generator, stamp_s: float) -> ScanInput:
    n = 1081
    r = 0.8 + 2.5 * np.abs(np.sin(np.linspace(0, 5, n) + rng.uniform(0, 6))) + rng.normal(0, 0.02, n)
    r[rng.uniform(size=n) < 0.05] = np.inf
    return ScanInput(ranges_m=r, angle_min_rad=-0.75 * math.pi, angle_increment_rad=1.5 * math.pi / (n - 1),
                     range_min_m=0.05, range_max_m=10.0, stamp_s=stamp_s)


def _state(model: FieldObstacleModel) -> list[np.ndarray]:
    m, f = model.memory, model.field
    return [m._occ, m._evidence, m._pt, m._count, m._t_hit, m._t_seen, model.points_odom,
            f._points, f._base_pts, f._base_extra, f._board_pts, f._board_extra]


@pytest.mark.parametrize("seed", range(3))
def test_one_pass_over_a_cycles_scans_equals_one_update_per_scan(seed: int) -> None:
    # A short memory (cells forgotten 0.9 s after their last hit) and gaps of up to 1.2 s between
    # cycles, the rear scan up to 20 ms after the front one: cells are forgotten at the front
    # scan's stamp and hit again by the rear scan of the same cycle.
    params = FieldParams(memory_decay_s=0.3)
    per_scan, one_pass = (FieldObstacleModel(params, (0.48, 0.40), 0.9144) for _ in range(2))
    rng = np.random.default_rng(seed)
    pose = np.zeros(3)
    t_s = 0.0
    forgetting_mattered = 0
    for _ in range(60):
        t_s += float(rng.choice([0.025, 0.05, rng.uniform(0.5, 1.2)]))
        pose = pose + np.array([rng.normal(0, 0.05), rng.normal(0, 0.05), rng.normal(0, 0.05)])
        scans = [(_scan(rng, t_s), FRONT)]
        if rng.uniform() < 0.8:
            scans.append((_scan(rng, t_s + float(rng.uniform(0.0, 0.02))), REAR))
        # the one pass without the forgetting at the first scan's stamp, from the same memory and
        # with the same partner mask: what the forgetting guards against
        no_forget = copy.deepcopy(per_scan.memory)
        human = human_position_odom(pose, T_BASE_BOARD_END, params.human_offset_m)
        for scan, laser in scans:
            no_forget.insert_scan(scan, pose, laser, human)
        no_forget.points(scans[-1][0].stamp_s)
        for scan, laser in scans:
            per_scan.ingest_scan(scan, pose, laser, T_BASE_BOARD_END, BOARD_POSE_BASE)
        one_pass.ingest_scans(scans, pose, T_BASE_BOARD_END, BOARD_POSE_BASE)
        for a, b in zip(_state(per_scan), _state(one_pass), strict=True):
            np.testing.assert_array_equal(a, b)
        wrench = np.array([rng.normal(0, 5), rng.normal(0, 5), 0.0, 0.0, 0.0, rng.normal(0, 1)])
        sa = per_scan.step(pose, wrench, 0.01, BOARD_POSE_BASE)
        sb = one_pass.step(pose, wrench, 0.01, BOARD_POSE_BASE)
        np.testing.assert_array_equal(sa.wrench_obs, sb.wrench_obs)
        assert (sa.blocked, sa.clearance_m) == (sb.blocked, sb.clearance_m)
        forgetting_mattered += not np.array_equal(per_scan.memory._count, no_forget._count)
    assert forgetting_mattered > 0  # the test exercised the forgetting between the two scans
