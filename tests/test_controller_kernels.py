"""The controller's board-and-arm cover in one compiled call (issue 16, session 13) equals the code
it replaced (tests/reference/controller_cover.py) to the bit: the filter's points in base_link, the
partner's mask, the two rectangles and the safety filter's body table, on seeded random arm
configurations, poses and point clouds (with points on the partner, none, and non-finite ones).
The desired grasp pose's error in one compiled call (session 16) equals its Python steps
(``Controller._desired_pose_error_in_python``) to the bit."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from loadshare._controller_kernels import cover_board_and_arm, desired_pose_error
from loadshare.controller import Controller
from loadshare.errors import InputError
from loadshare.params import ControllerParams
from loadshare.safety.filter import BodyRectangle
from reference.controller_cover import bodies_table as reference_table
from reference.controller_cover import cover_board_and_arm as reference_cover


@pytest.fixture(scope="module")
def controller() -> Iterator[Controller]:
    c = Controller(ControllerParams())
    yield c
    c.close()


def _inputs(rng: np.random.Generator, controller: Controller, case: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = controller.robot_model
    q = model.nominal_arm_configuration() + rng.normal(0.0, 0.3, 6)
    T_base_grasp = model.frame_pose_base(q, "grasp")
    pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)])
    n = [0, 1, 2, 37, 600][case % 5]
    pts_base = rng.uniform(-3.0, 3.0, (n, 2))
    if n > 2:  # some on the partner: around the far end of the board, ahead of the grasp
        pts_base[: n // 4] = T_base_grasp[:2, 3] + [1.3, 0.0] + rng.normal(0.0, 0.3, (n // 4, 2))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    pts_odom = pose[:2] + pts_base @ np.array([[c, s], [-s, c]])
    if case % 7 == 3 and n > 0:
        pts_odom[0] = [np.nan, 1.0]
    return np.ascontiguousarray(pts_odom), pose, T_base_grasp


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_cover_equals_the_reference_to_the_bit(seed: int, controller: Controller) -> None:
    rng = np.random.default_rng(seed)
    p = controller.params
    mount = (float(p.robot.arm_mount_xyz_m[0]), float(p.robot.arm_mount_xyz_m[1]))
    T_grasp_board = controller._T_grasp["board"]
    masked = 0
    for case in range(200):
        pts_odom, pose, T_base_grasp = _inputs(rng, controller, case)
        args = (p.robot.board_length_m, p.field_model.board_width_m)
        tail = (p.safety.arm_half_width_m, p.field_model.human_offset_m,
                p.field_model.human_mask_radius_m)
        ref_points, ref_bodies = reference_cover(pts_odom, pose, T_base_grasp, T_grasp_board,
                                                 *args, mount, *tail)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        points, shapes = cover_board_and_arm(pts_odom, float(pose[0]), float(pose[1]), c, s,
                                             T_base_grasp, T_grasp_board, *args, *mount, *tail)
        np.testing.assert_array_equal(points, ref_points)
        masked += len(pts_odom) - len(points)
        expected = np.array([(*b.half_extents_m, *b.center_xy_m, b.yaw_rad) for b in ref_bodies])
        np.testing.assert_array_equal(shapes, expected)

        # the filter's table from these shapes, as set_extra_bodies built it in Python
        sf = controller.safety_filter
        assert sf is not None
        sf.set_extra_shapes(shapes, np.array([True, False]))
        table, frames, radius = reference_table(
            sf.bodies[0].half_extents_m, ref_bodies, sf.params.d_stop_m,
            sf.params.max_penetration_m)
        np.testing.assert_array_equal(sf._bodies_table, table)
        np.testing.assert_array_equal(sf._frames, frames)
        assert sf._radius == radius
        for ours, ref in zip(sf.bodies[1:], ref_bodies, strict=True):
            assert (ours.half_extents_m, ours.center_xy_m, ours.yaw_rad,
                    ours.above_what_is_inside) == (ref.half_extents_m, ref.center_xy_m,
                                                   ref.yaw_rad, ref.above_what_is_inside)
    assert masked > 0  # the partner's points were dropped in some cases


def test_bodies_without_a_move_have_no_frame_and_the_radius_is_the_largest(
    controller: Controller,
) -> None:
    sf = controller.safety_filter
    assert sf is not None
    hx, hy = sf.bodies[0].half_extents_m
    # a body at the origin, unturned, is not moved (its radius ties the footprint's); the second is
    # moved and reaches farther
    sf.set_extra_bodies((BodyRectangle((hx, hy)), BodyRectangle((0.1, 0.1), (0.3, 0.4), 0.5)))
    table, frames, radius = reference_table(
        (hx, hy), sf.bodies[1:], sf.params.d_stop_m, sf.params.max_penetration_m)
    np.testing.assert_array_equal(sf._bodies_table, table)
    assert frames.shape == sf._frames.shape == (1, 7) and sf._frames[0, 0] == 2.0
    assert sf._radius == radius == max(math.hypot(hx, hy), 0.5 + math.hypot(0.1, 0.1))
    sf.set_extra_bodies(())
    assert sf._frames.shape == (0, 7) and sf._bodies_table.shape == (1, 8)


@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_pose_error_equals_the_python_steps_to_the_bit(
    seed: int, controller: Controller
) -> None:
    rng = np.random.default_rng(100 + seed)
    model, safety = controller.robot_model, controller.params.safety
    bounded = 0
    for case in range(400):
        q = model.nominal_arm_configuration() + rng.normal(0.0, 0.4, 6)
        T_base_grasp = model.frame_pose_base(q, "grasp")
        # X_error inside, near and beyond both workspace bounds; rates of either sign
        x_error = np.concatenate([rng.normal(0.0, [0.05, 0.2, 0.5][case % 3], 3),
                                  rng.normal(0.0, [0.1, 0.5, 1.5][case % 3], 3)])
        twist = rng.normal(0.0, 0.3, 6)
        done, x_b, v_b, pose_error = desired_pose_error(
            x_error, twist, safety.max_ee_offset_m, safety.max_ee_angle_rad,
            controller.p_eq_base, controller.R_eq_base, T_base_grasp)
        assert done
        expected = controller._desired_pose_error_in_python(x_error, twist, T_base_grasp)
        for ours, theirs in zip((x_b, v_b, pose_error), expected, strict=True):
            np.testing.assert_array_equal(ours, theirs)
            assert np.array_equal(np.signbit(ours), np.signbit(theirs))
        bounded += not np.array_equal(x_b, x_error)
    assert 100 <= bounded <= 350  # both bounds reached in some cases, not in all


def test_a_pose_error_of_non_finite_inputs_is_left_to_the_python_which_raises(
    controller: Controller,
) -> None:
    safety = controller.params.safety
    T_base_grasp = controller.robot_model.frame_pose_base(
        controller.robot_model.nominal_arm_configuration(), "grasp")
    good = np.zeros(6)
    for bad_x, bad_v in ((np.array([np.nan, 0, 0, 0, 0, 0.0]), good),
                         (good, np.array([0, 0, 0, 0, np.inf, 0.0]))):
        done = desired_pose_error(bad_x, bad_v, safety.max_ee_offset_m, safety.max_ee_angle_rad,
                                  controller.p_eq_base, controller.R_eq_base, T_base_grasp)[0]
        assert not done
        with pytest.raises(InputError, match="must be 6 finite"):
            controller._desired_pose_error_in_python(bad_x, bad_v, T_base_grasp)
    # a grasp pose that is not finite
    T_bad = T_base_grasp.copy()
    T_bad[1, 1] = np.nan
    done = desired_pose_error(good, good, safety.max_ee_offset_m, safety.max_ee_angle_rad,
                              controller.p_eq_base, controller.R_eq_base, T_bad)[0]
    assert not done
    with pytest.raises(InputError, match="finite 3×3"):
        controller._desired_pose_error_in_python(good, good, T_bad)
