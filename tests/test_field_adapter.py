"""The field model's display costmap, published when first read (issue 16), is the map the old
timing published at the start of each cycle (tests/reference/field_adapter.py), whenever it is read."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.bench import _bench_scene
from loadshare.footprint import footprint_half_extents
from loadshare.obstacles.model import ModelContext
from loadshare.params import ControllerParams
from reference.field_adapter import FieldModel as ReferenceFieldModel


@pytest.mark.parametrize("read_every", [1, 2, 3, 7])
def test_the_published_costmap_is_the_one_the_old_timing_published(read_every: int) -> None:
    ours, bench = _bench_scene(ControllerParams())
    ref, bench_ref = _bench_scene(ControllerParams())
    p = ref.params
    ref.obstacles.close()
    ref.obstacles = ReferenceFieldModel(ModelContext(
        params=p, half_extents_m=footprint_half_extents(p.costmap.footprint_m),
        T_grasp_board=ref._T_grasp["board"], T_grasp_board_end=ref._T_grasp["board_end"],
        keep_points=True))
    rng = np.random.default_rng(read_every)
    try:
        for k in range(120):
            with_scan = k % 3 == 0 or rng.uniform() < 0.2
            for c, b in ((ours, bench), (ref, bench_ref)):
                cmd = c.step(b.inputs(with_scan=with_scan), 0.01)
                b.apply(cmd.twist_base, cmd.joint_velocities_radps, 0.01)
            if k % read_every == 0:
                a, r = ours.costmap, ref.costmap
                np.testing.assert_array_equal(a.published, r.published, err_msg=f"step {k}")
                np.testing.assert_array_equal(a.published_origin_m, r.published_origin_m)
        assert ours.costmap.published.any()  # the scans did mark something
    finally:
        ours.close()
        ref.close()


def test_without_the_display_costmap_the_commands_are_the_same_and_the_map_stays_empty() -> None:
    # the simulator builds its controller with display_costmap=False (nothing reads the map there)
    from loadshare.controller import Controller

    shown, bench = _bench_scene(ControllerParams())
    unused, bench_hidden = _bench_scene(ControllerParams())  # the same scene, a second copy
    unused.close()
    hidden = Controller(ControllerParams(), display_costmap=False)
    try:
        for k in range(150):
            with_scan = k % 4 == 0
            a = shown.step(bench.inputs(with_scan=with_scan), 0.01)
            b = hidden.step(bench_hidden.inputs(with_scan=with_scan), 0.01)
            for x, y in ((a.twist_base, b.twist_base),
                         (a.joint_velocities_radps, b.joint_velocities_radps),
                         (a.joint_positions_target_rad, b.joint_positions_target_rad),
                         (a.signals.wrench_obs, b.signals.wrench_obs)):
                np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
            bench.apply(a.twist_base, a.joint_velocities_radps, 0.01)
            bench_hidden.apply(b.twist_base, b.joint_velocities_radps, 0.01)
        assert shown.costmap.published.any() and not hidden.costmap.published.any()
        assert np.abs(a.signals.wrench_obs).max() > 0.0  # the field did push: points were seen
    finally:
        shown.close()
        hidden.close()
