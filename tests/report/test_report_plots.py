"""Thesis figures: what is drawn is the recording, in the thesis' colours, frames and units."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from loadshare.errors import ParameterError
from loadshare.report import plots
from loadshare.report.costmap_replay import CostmapReplay
from loadshare.report.rundata import load_run


def _box(run: Any) -> tuple[tuple[float, float], tuple[float, float, float]]:
    ob = run.meta["obstacles"][0]
    return tuple(ob["center_m"]), tuple(ob["half_extents_m"])  # type: ignore[return-value]


def test_velocity_plot_draws_recorded_base_and_ee_velocity_and_both_forces(
    frontal_run: Any,
) -> None:
    drawn = plots.plot_velocity_response(frontal_run, "x")
    r = frontal_run
    np.testing.assert_array_equal(drawn.lines["base"].get_xdata(), r["t_s"])
    np.testing.assert_array_equal(drawn.lines["base"].get_ydata(), r["base_twist_base"][:, 0])
    np.testing.assert_array_equal(drawn.lines["ee"].get_ydata(), r["grasp_twist_base"][:, 0])
    np.testing.assert_array_equal(drawn.lines["f_ext"].get_ydata(), r["wrench_ext"][:, 0])
    np.testing.assert_array_equal(drawn.lines["f_obs"].get_ydata(), r["wrench_obs"][:, 0])
    # thesis colours: base black, EE black dotted, F_ext red, F_obs blue; forces on the twin axis
    assert to_rgb(drawn.lines["base"].get_color()) == (0.0, 0.0, 0.0)
    assert drawn.lines["ee"].get_linestyle() == ":"
    assert to_rgb(drawn.lines["f_ext"].get_color())[0] > 0.8
    assert to_rgb(drawn.lines["f_obs"].get_color())[2] > 0.8
    assert drawn.lines["f_ext"].axes is drawn.ax_force
    # zero of velocity and force at the same height, so signs read together
    lo_v, hi_v = drawn.ax.get_ylim()
    lo_f, hi_f = drawn.ax_force.get_ylim()
    assert lo_v / (hi_v - lo_v) == pytest.approx(lo_f / (hi_f - lo_f))


def test_yaw_panel_shows_angular_velocity_and_torque_about_z(frontal_run: Any) -> None:
    rng = np.random.default_rng(0)
    arrays = dict(frontal_run.arrays)
    n = len(arrays["t_s"])
    for key, width in (
        ("base_twist_base", 3),
        ("grasp_twist_rel_base", 6),
        ("wrench_ext", 6),
        ("wrench_obs", 3),
    ):
        arrays[key] = rng.normal(size=(n, width))
    run = dataclasses.replace(frontal_run, arrays=arrays)
    drawn = plots.plot_velocity_response(run, "yaw", ee="relative")
    np.testing.assert_array_equal(drawn.lines["base"].get_ydata(), arrays["base_twist_base"][:, 2])
    np.testing.assert_array_equal(
        drawn.lines["ee"].get_ydata(), arrays["grasp_twist_rel_base"][:, 5]
    )
    np.testing.assert_array_equal(drawn.lines["f_ext"].get_ydata(), arrays["wrench_ext"][:, 5])
    np.testing.assert_array_equal(drawn.lines["f_obs"].get_ydata(), arrays["wrench_obs"][:, 2])


def test_an_unknown_axis_is_rejected_with_the_field_name(frontal_run: Any) -> None:
    with pytest.raises(ParameterError, match="axis"):
        plots.plot_velocity_response(frontal_run, "z")  # type: ignore[arg-type]


def test_thesis_axes_are_the_ones_that_carry_force(frontal_run: Any) -> None:
    assert plots.thesis_axes(frontal_run) == ("x",)
    arrays = dict(frontal_run.arrays)
    f_obs = arrays["wrench_obs"].copy()
    f_obs[:, 1] = 3.0  # a lateral obstacle force half the pull: y joins
    run = dataclasses.replace(frontal_run, arrays={**arrays, "wrench_obs": f_obs})
    assert plots.thesis_axes(run) == ("x", "y")
    fig = plots.plot_velocity_figure(run)
    assert len([a for a in fig.axes if a.get_ylabel().startswith("v_")]) == 2


def test_costmap_at_closest_approach_shows_the_box_face_lethal_and_the_base_as_120(
    frontal_run: Any,
) -> None:
    (cx, _), (hx, _, _) = _box(frontal_run)
    drawn = plots.plot_costmap(frontal_run)
    k = len(frontal_run["t_s"]) - 1  # the approach is monotonic: closest at the end
    assert drawn.row == k
    snap = drawn.snapshot
    face_x = cx - hx
    assert snap.source == "scans"
    assert snap.cost_at((face_x + 0.01, 0.0)) == 100  # the scanned front face is lethal
    # the base's front edge is 0.12 m = 4 cells from the face (thesis 7.2.1): inside the
    # inscribed radius
    front_edge = frontal_run["base_pose_odom"][k, 0] + 0.48
    assert face_x - front_edge == pytest.approx(0.12, abs=1e-6)
    assert snap.cost_at((front_edge - 0.01, 0.0)) == 99
    # costs rise monotonically from the base centre to the face along the pull
    xs = np.arange(frontal_run["base_pose_odom"][k, 0], face_x, snap.resolution_m)
    costs = [snap.cost_at((x, 0.0)) for x in xs]
    assert costs == sorted(costs)
    shown = np.asarray(drawn.image.get_array())
    base_cell = (
        int((0.0 - snap.origin_m[1]) / snap.resolution_m),
        int((frontal_run["base_pose_odom"][k, 0] - snap.origin_m[0]) / snap.resolution_m),
    )
    assert shown[base_cell] == plots.FIG7_7_LETHAL_DISPLAY


def test_scan_replay_and_obstacle_geometry_agree_on_the_visible_face(frontal_run: Any) -> None:
    (cx, _), (hx, hy, _) = _box(frontal_run)
    t_end = float(frontal_run["t_s"][-1])
    from_scans = CostmapReplay(frontal_run).at(t_end)
    no_scans = {k: v for k, v in frontal_run.arrays.items() if not k.startswith("scan_")}
    from_geometry = CostmapReplay(dataclasses.replace(frontal_run, arrays=no_scans)).at(t_end)
    assert from_geometry.source == "geometry"
    np.testing.assert_allclose(from_scans.origin_m, from_geometry.origin_m, atol=1e-9)
    face_x = cx - hx
    for y in np.linspace(-hy + 0.02, hy - 0.02, 7):
        assert (
            from_scans.cost_at((face_x + 0.01, y))
            == from_geometry.cost_at((face_x + 0.01, y))
            == 100
        )
        assert from_scans.cost_at((face_x - 0.3, y)) == from_geometry.cost_at((face_x - 0.3, y))


def test_trajectory_plot_follows_the_base_and_outlines_it_every_two_seconds(
    frontal_run: Any,
) -> None:
    drawn = plots.plot_trajectory(frontal_run, every_s=2.0)
    np.testing.assert_array_equal(drawn.base.get_xdata(), frontal_run["base_pose_odom"][:, 0])
    np.testing.assert_array_equal(
        drawn.human.get_ydata(), frontal_run["human_body_position_odom"][:, 1]
    )
    assert len(drawn.footprints) == 3  # rows 0, 200 and the last (399)
    last = drawn.footprints[-1].get_xy()[:4]
    x_end = frontal_run["base_pose_odom"][-1, 0]
    assert sorted({round(float(v), 9) for v in last[:, 0]}) == [
        round(x_end - 0.48, 9),
        round(x_end + 0.48, 9),
    ]
    box = drawn.obstacles[0].get_xy()[:4]
    np.testing.assert_allclose(box.mean(axis=0), _box(frontal_run)[0], atol=1e-12)
    assert len(drawn.boards.get_segments()) == 3


def test_write_plots_writes_the_three_figures_as_png(tmp_path: Path, frontal_dir: Path) -> None:
    paths = plots.write_plots(load_run(frontal_dir), tmp_path / "plots", dpi=50)
    assert [p.name for p in paths] == list(plots.PLOT_FILES)
    for p in paths:
        with Image.open(p) as im:
            assert im.format == "PNG" and im.width > 100 and im.height > 100
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(plots.PLOT_FILES)
