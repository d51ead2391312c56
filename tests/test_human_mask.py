"""Human mask: the partner's legs are removed from the obstacle points, nothing else; fail-safe."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.kinematics import RobotModel
from loadshare.obstacles.human_mask import human_keep_mask, human_position_odom, mask_human
from loadshare.params import FieldParams


def leg_points(centre: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """LIDAR returns on two leg capsules (radius 0.07 m, 0.22 m apart) facing the robot."""
    out = []
    for side in (-0.11, 0.11):
        a = rng.uniform(math.pi / 2, 3 * math.pi / 2, 30)
        out.append(centre + np.array([0.0, side]) + 0.07 * np.column_stack([np.cos(a), np.sin(a)]))
    return np.vstack(out)


def test_the_mask_removes_the_human_and_nothing_else() -> None:
    rng = np.random.default_rng(0)
    p = FieldParams()
    board_end = np.array([1.91, 0.0])
    human = board_end + np.array([p.human_offset_m, 0.0])
    legs = leg_points(human, rng)
    wall = np.column_stack([np.linspace(-1.0, 4.0, 101), np.full(101, 0.8)])  # 0.8 m to the side
    box = np.array([[3.2, -0.3], [3.2, 0.3], [3.5, 0.0]])  # behind the human, beyond the radius
    pts = np.vstack([wall, legs, box])
    kept = mask_human(pts, board_end, p.human_mask_radius_m, board_axis_xy_odom=np.array([1.0, 0.0]),
                      offset_m=p.human_offset_m)
    np.testing.assert_array_equal(kept, np.vstack([wall, box]))


@pytest.mark.parametrize("board_end", [None, np.array([np.nan, 0.0]), np.array([1.0, 2.0, 3.0])])
def test_without_kinematics_nothing_is_removed(board_end: np.ndarray | None) -> None:
    pts = np.array([[1.9, 0.0], [2.2, 0.1], [0.0, 3.0]])
    np.testing.assert_array_equal(mask_human(pts, board_end, 0.45), pts)
    assert human_keep_mask(pts, board_end, 0.45).all()
    assert human_position_odom(np.zeros(3), None) is None
    assert human_position_odom(np.zeros(3), np.full((4, 4), np.nan)) is None


def test_the_human_position_follows_the_board_end_frame_and_the_base_pose() -> None:
    model = RobotModel()
    q_arm = model.nominal_arm_configuration()
    T = model.frame_pose_base(q_arm, "board_end")
    assert T[0, 3] == pytest.approx(1.0 + 0.9144, abs=1e-6)  # X_eq 1 m ahead, board along base x
    pose = np.array([2.0, -1.0, math.pi / 2])
    xy = human_position_odom(pose, T, offset_m=0.35)
    assert xy is not None
    # facing +y in odom: the human stands (1.9144 + 0.35) m along odom y from the base
    np.testing.assert_allclose(xy, [2.0 - T[1, 3], -1.0 + 1.9144 + 0.35], atol=1e-6)


def test_compiled_keep_mask_equals_the_numpy_expression_it_replaced() -> None:
    # issue 16: the mask was `einsum("ij,ij->i", rel, rel) > r²` (kept here as the reference)
    rng = np.random.default_rng(5)
    for _ in range(50):
        pts = rng.uniform(-3.0, 3.0, (int(rng.integers(0, 2000)), 2))
        h = rng.uniform(-1.0, 1.0, 2)
        r = float(rng.uniform(0.05, 1.5))
        rel = pts - h
        np.testing.assert_array_equal(human_keep_mask(pts, h, r), np.einsum("ij,ij->i", rel, rel) > r * r)


def test_the_human_position_equals_the_numpy_reference_to_the_bit() -> None:
    from loadshare.rotations import matrix_from_rotvec
    from reference.human_mask import human_position_odom as reference_position

    rng = np.random.default_rng(5)
    for k in range(2000):
        pose = rng.normal(0.0, 3.0, 3)
        T = np.eye(4)
        T[:3, :3] = matrix_from_rotvec(rng.normal(0.0, 2.0, 3))
        T[:3, 3] = rng.normal(0.0, 1.0, 3)
        if k % 50 == 0:
            T[:2, 0] = 0.0  # the board vertical: no direction along it
        if k % 97 == 0:
            T[int(rng.integers(4)), int(rng.integers(4))] = rng.choice([np.nan, np.inf, 1e308])
        offset = float(rng.uniform(0.0, 0.5))
        ours, ref = human_position_odom(pose, T, offset), reference_position(pose, T, offset)
        if ref is None:
            assert ours is None
        else:
            assert ours is not None
            np.testing.assert_array_equal(ours, ref)


def test_the_checked_form_of_the_keep_mask_is_the_mask() -> None:
    from loadshare.obstacles.human_mask import human_keep_mask_checked

    rng = np.random.default_rng(8)
    for n in (1, 2, 50, 400):
        pts = rng.uniform(-3.0, 3.0, (n, 2))
        h = rng.uniform(-1.0, 1.0, 2)
        expected = human_keep_mask(pts, h, 0.8)
        got = human_keep_mask_checked(pts, float(h[0]), float(h[1]), 0.8)
        assert np.array_equal(got, expected)
        if n >= 50:
            assert 0 < expected.sum() < n  # some points masked, some kept
