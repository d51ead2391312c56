"""Tests of the thesis obstacle force F_obs = −k_obs ∇U (thesis (6.1), docs/spec.md §5.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.costmap import Costmap, translate_cost
from loadshare.errors import InputError, ParameterError
from loadshare.obstacles.thesis_force import cost_gradient_odom, thesis_obstacle_force
from loadshare.params import CostmapParams
from reference.costmap_reference import cost_table

K_OBS = 0.075  # [N per (cost unit/m)] ObstacleParams default
ROBOT_XY = (0.01, 0.01)  # off the cell boundaries of the window it opens


def wall_costmap(x_wall_m: float, pose: tuple[float, float, float] = (*ROBOT_XY, 0.0)) -> Costmap:
    """A fresh costmap around ``pose`` with a wall x = x_wall_m (odom) seen from its centre."""
    cm = Costmap(CostmapParams())
    wall = [(x_wall_m, y) for y in np.arange(-1.4, 1.4, 0.01)]
    cm.update_from_points(pose, wall, pose[:2])
    return cm


def test_force_is_zero_in_free_space() -> None:
    cm = Costmap(CostmapParams())
    cm.update_from_points((*ROBOT_XY, 0.3), np.zeros((0, 2)), ROBOT_XY)
    np.testing.assert_array_equal(thesis_obstacle_force(cm, (*ROBOT_XY, 0.3), K_OBS), np.zeros(3))
    far = wall_costmap(ROBOT_XY[0] + 1.2)  # beyond 0.953 m the cost is 0 around the robot
    np.testing.assert_array_equal(thesis_obstacle_force(far, (*ROBOT_XY, 0.0), K_OBS), np.zeros(3))


def test_force_at_a_cell_centre_is_minus_k_times_the_central_difference_of_the_published_cost() -> (
    None
):
    x_wall = ROBOT_XY[0] + 0.7
    cm = wall_costmap(x_wall)
    i, j = cm.world_to_cell(ROBOT_XY)
    i_wall, _ = cm.world_to_cell((x_wall, 0.0))
    # the wall is a full column of lethal cells: a cell's nearest obstacle is i_wall − i cells away
    u_east, u_west = translate_cost(
        cost_table([i_wall - (i + 1), i_wall - (i - 1)], 0.03, cm.inscribed_radius_m, 10.0)
    )
    assert 0 < u_west < u_east < 99
    assert (cm.published[j, i + 1], cm.published[j, i - 1]) == (u_east, u_west)
    expected_fx = -K_OBS * (int(u_east) - int(u_west)) / (2 * 0.03)
    centre = cm.cell_center(i, j)
    force = thesis_obstacle_force(cm, (*centre, 0.0), K_OBS)
    assert force[0] == pytest.approx(expected_fx, rel=1e-12)
    assert force[1] == 0.0 and force[2] == 0.0  # the wall is symmetric about the robot's row


def test_force_between_cell_centres_interpolates_the_centre_gradients_bilinearly() -> None:
    cm = Costmap(CostmapParams())
    obstacles = [(ROBOT_XY[0] + 0.62, ROBOT_XY[1] + 0.31), (ROBOT_XY[0] - 0.2, ROBOT_XY[1] - 0.71)]
    cm.update_from_points((*ROBOT_XY, 0.0), obstacles, ROBOT_XY)
    i, j = cm.world_to_cell(ROBOT_XY)
    corners = {
        (a, b): cost_gradient_odom(cm, cm.cell_center(i + a, j + b)) for a in (0, 1) for b in (0, 1)
    }
    u = cm.published.astype(float)
    np.testing.assert_allclose(
        corners[(0, 0)], [(u[j, i + 1] - u[j, i - 1]) / 0.06, (u[j + 1, i] - u[j - 1, i]) / 0.06]
    )
    x0, y0 = cm.cell_center(i, j)
    for tx, ty in ((0.5, 0.0), (0.25, 0.75), (0.9, 0.1)):
        g = cost_gradient_odom(cm, (x0 + tx * 0.03, y0 + ty * 0.03))
        expected = (
            (1 - tx) * (1 - ty) * corners[(0, 0)]
            + tx * (1 - ty) * corners[(1, 0)]
            + (1 - tx) * ty * corners[(0, 1)]
            + tx * ty * corners[(1, 1)]
        )
        np.testing.assert_allclose(g, expected, rtol=1e-9, atol=1e-9)


def test_force_is_continuous_across_cell_boundaries() -> None:
    cm = wall_costmap(ROBOT_XY[0] + 0.62)
    xs = np.arange(ROBOT_XY[0] - 0.045, ROBOT_XY[0] + 0.045, 0.0005)  # three cells, 0.5 mm steps
    fx = np.array([thesis_obstacle_force(cm, (x, ROBOT_XY[1], 0.0), K_OBS)[0] for x in xs])
    centre_steps = np.abs(np.diff(fx[::60]))  # jumps a piecewise-constant gradient would make
    assert np.max(np.abs(np.diff(fx))) < 0.05 * np.max(np.abs(fx))
    assert np.max(centre_steps) > 1.0


def test_force_points_away_from_a_single_obstacle() -> None:
    for angle in np.linspace(-math.pi, math.pi, 9)[:-1]:
        obstacle = (ROBOT_XY[0] + 0.72 * math.cos(angle), ROBOT_XY[1] + 0.72 * math.sin(angle))
        cm = Costmap(CostmapParams())
        cm.update_from_points((*ROBOT_XY, 0.0), [obstacle], ROBOT_XY)
        force = thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), K_OBS)
        away = np.array([-math.cos(angle), -math.sin(angle)])
        assert np.linalg.norm(force[:2]) > 0
        assert force[:2] @ away / np.linalg.norm(force[:2]) > math.cos(math.radians(30)), angle


def test_force_grows_as_the_robot_approaches_through_the_proximity_band() -> None:
    # robot centre 0.86 m down to 0.53 m from a wall ahead. The cost is integer and the stencil two
    # cells wide, so the force grows in steps (thesis limit, docs/spec.md §8); nearer than about 0.5 m the
    # wall enters the footprint outline and footprint clearing removes it.
    gaps = np.arange(0.86, 0.52, -0.03)
    magnitudes = []
    for gap in gaps:
        cm = wall_costmap(ROBOT_XY[0] + gap)
        force = thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), K_OBS)
        assert force[0] <= 0.0 and force[1] == 0.0
        magnitudes.append(-force[0])
    assert np.all(np.diff(magnitudes) >= 0), magnitudes
    assert magnitudes[-1] > 10 * magnitudes[1] > 0
    assert len(set(magnitudes)) >= 5


def test_force_is_expressed_in_base_link_axes() -> None:
    obstacles = [(ROBOT_XY[0] + 0.75, ROBOT_XY[1] + 0.2), (ROBOT_XY[0] + 0.7, ROBOT_XY[1] - 0.4)]
    forces = {}
    for yaw in (0.0, 0.8, math.pi / 2, -2.5):
        cm = Costmap(
            CostmapParams()
        )  # same position, same window; the footprint misses the obstacles
        cm.update_from_points((*ROBOT_XY, yaw), obstacles, ROBOT_XY)
        forces[yaw] = thesis_obstacle_force(cm, (*ROBOT_XY, yaw), K_OBS)
    f_odom = forces[0.0][:2]
    assert np.linalg.norm(f_odom) > 1.0
    for yaw, force in forces.items():
        c, s = math.cos(yaw), math.sin(yaw)
        np.testing.assert_allclose(
            force[:2], [c * f_odom[0] + s * f_odom[1], -s * f_odom[0] + c * f_odom[1]], atol=1e-12
        )
        assert force[2] == 0.0


def test_force_is_zero_on_the_centre_line_of_a_passage_and_restoring_beside_it() -> None:
    # walls 0.6 m left and right of the robot's row: the two costs cancel on the centre line
    cm = Costmap(CostmapParams())
    i0, j0 = 49, 49
    cm.update_from_points((*ROBOT_XY, 0.0), np.zeros((0, 2)), ROBOT_XY)
    y_centre = cm.cell_center(i0, j0)[1]
    walls = [(x, y_centre + dy) for x in np.arange(-1.2, 1.2, 0.01) for dy in (-0.6, 0.6)]
    cm.update_from_points((*ROBOT_XY, 0.0), walls, ROBOT_XY)
    x_robot = cm.cell_center(i0, j0)[0]
    centre = thesis_obstacle_force(cm, (x_robot, y_centre, 0.0), K_OBS)
    assert centre[1] == 0.0
    left = thesis_obstacle_force(cm, (x_robot, y_centre + 0.09, 0.0), K_OBS)
    right = thesis_obstacle_force(cm, (x_robot, y_centre - 0.09, 0.0), K_OBS)
    assert left[1] < 0.0 < right[1]
    assert left[1] == pytest.approx(-right[1])


def test_force_is_zero_off_the_map_and_near_its_edge() -> None:
    cm = wall_costmap(1.45)
    assert cost_gradient_odom(cm, (1.45 + 0.5, 0.01)) is None
    np.testing.assert_array_equal(thesis_obstacle_force(cm, (5.0, 0.0, 0.0), K_OBS), np.zeros(3))
    assert cm.published[49, 98] > 0  # the cost varies there, but the 4 × 4 stencil leaves the map
    x_edge = cm.origin_m[0] + 100 * 0.03
    for x in (x_edge - 0.001, x_edge - 0.044):  # within 1.5 cells of the window's edge
        np.testing.assert_array_equal(thesis_obstacle_force(cm, (x, 0.01, 0.0), K_OBS), np.zeros(3))
    inner = thesis_obstacle_force(cm, (*cm.cell_center(77, 49), 0.0), K_OBS)  # 20 cells off
    assert inner[0] < 0.0


def test_force_scales_with_k_obs_and_rejects_bad_arguments() -> None:
    cm = wall_costmap(ROBOT_XY[0] + 0.7)
    base = thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), 1.0)
    np.testing.assert_allclose(thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), 0.3), 0.3 * base)
    np.testing.assert_array_equal(thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), 0.0), np.zeros(3))
    with pytest.raises(ParameterError, match="k_obs"):
        thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), -1.0)
    with pytest.raises(ParameterError, match="k_obs"):
        thesis_obstacle_force(cm, (*ROBOT_XY, 0.0), math.nan)
    with pytest.raises(InputError, match="pose_base_odom"):
        thesis_obstacle_force(cm, (0.0, 0.0), 1.0)


def _gradient_python(costmap: Costmap, xy: tuple[float, float]) -> np.ndarray | None:
    """The gradient as the module computed it in Python before its kernel (verbatim)."""
    x, y = float(xy[0]), float(xy[1])
    res = costmap.resolution_m
    origin_x, origin_y = costmap.origin_xy_m
    fx, fy = (x - origin_x) / res - 0.5, (y - origin_y) / res - 0.5
    i0, j0 = math.floor(fx), math.floor(fy)
    size_x, size_y = costmap.size_cells
    if i0 < 1 or j0 < 1 or i0 + 2 > size_x - 1 or j0 + 2 > size_y - 1:
        return None
    b = costmap.published_block(i0 - 1, j0 - 1, 4, 4).tolist()
    if min(min(row) for row in b) < 0:
        return None
    tx, ty = fx - i0, fy - j0
    two_res = 2.0 * res
    g_x = g_y = 0.0
    for r, wy in ((0, 1.0 - ty), (1, ty)):
        for c, wx in ((0, 1.0 - tx), (1, tx)):
            w = wy * wx
            g_x += w * ((b[r + 1][c + 2] - b[r + 1][c]) / two_res)
            g_y += w * ((b[r + 2][c + 1] - b[r][c + 1]) / two_res)
    return np.array([g_x, g_y])


def test_compiled_gradient_equals_the_python_formula_to_the_bit() -> None:
    from loadshare.io_types import ScanInput

    rng = np.random.default_rng(3)
    cm = Costmap(CostmapParams())
    defined = undefined = 0
    for _ in range(60):
        r = rng.uniform(0.3, 3.0, 1081)
        scan = ScanInput(ranges_m=r, angle_min_rad=-2.356, angle_increment_rad=0.00436,
                         range_min_m=0.06, range_max_m=10.0, stamp_s=0.0, frame="laser")
        pose = rng.normal(0.0, 0.3, 3)
        cm.update_from_scans([(scan, pose)], pose)
        for _ in range(40):  # inside the window, near and at its edges
            xy = (float(pose[0] + rng.uniform(-1.6, 1.6)), float(pose[1] + rng.uniform(-1.6, 1.6)))
            expected, got = _gradient_python(cm, xy), cost_gradient_odom(cm, xy)
            if expected is None:
                assert got is None
                undefined += 1
            else:
                assert got is not None and got.tobytes() == expected.tobytes()
                defined += 1
    assert defined > 1000 and undefined > 100
