"""Signed distance of the rotated footprint rectangle to points: closed forms and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.footprint import rectangle_signed_distance

H = (0.48, 0.40)


def test_distances_of_points_around_an_axis_aligned_rectangle_are_the_closed_form() -> None:
    pts = np.array([[1.0, 0.0], [0.0, 1.0], [1.48, 1.40], [0.0, 0.0], [0.40, 0.0], [-0.48, 0.0]])
    d = rectangle_signed_distance([0.0, 0.0, 0.0], H, pts).distance_m
    np.testing.assert_allclose(d, [0.52, 0.60, np.sqrt(2.0), -0.40, -0.08, 0.0], atol=1e-15)


def test_rotating_the_rectangle_rotates_the_distance_field() -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(-2, 2, (200, 2))
    yaw = 0.7
    R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    pose = np.array([0.3, -0.2, yaw])
    d_rot = rectangle_signed_distance(pose, H, pts @ R.T + pose[:2]).distance_m
    d_ref = rectangle_signed_distance([0, 0, 0], H, pts).distance_m
    np.testing.assert_allclose(d_rot, d_ref, atol=1e-12)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (1.2, 0.1)])
def test_pose_gradient_matches_finite_differences(offset) -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform(-3, 3, (400, 2))
    pose = np.array([0.1, 0.2, 0.3])
    res = rectangle_signed_distance(pose, H, pts, offset)
    eps = 1e-7
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = eps
        fd = (
            rectangle_signed_distance(pose + dp, H, pts, offset).distance_m
            - rectangle_signed_distance(pose - dp, H, pts, offset).distance_m
        ) / (2 * eps)
        # Exclude the few points within eps of a kink (medial axis inside, corners outside).
        local = res.local_xy
        q = np.abs(local) - np.asarray(H)
        smooth = (np.abs(q[:, 0] - q[:, 1]) > 1e-4) & (np.min(np.abs(q), axis=1) > 1e-4)
        np.testing.assert_allclose(res.grad_pose[smooth, k], fd[smooth], atol=1e-6)
