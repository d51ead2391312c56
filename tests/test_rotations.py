"""SO(3) helpers against closed forms and scipy's independent Rotation implementation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from loadshare.errors import InputError
from loadshare.rotations import (
    matrix_from_quat,
    matrix_from_rotvec,
    quat_from_matrix,
    quat_from_rotvec,
    rotvec_from_matrix,
    rotvec_from_quat,
    skew,
    yaw_from_matrix,
    yaw_matrix,
)


def _random_axes(rng: np.random.Generator, n: int) -> np.ndarray:
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _test_rotvecs(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angles = np.concatenate(
        [
            rng.uniform(0.0, math.pi, 40),
            [0.0, 1e-12, 1e-8, 1e-4, math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9],
        ]
    )
    return _random_axes(rng, angles.size) * angles[:, None]


def test_exp_matches_scipy_and_is_a_proper_rotation() -> None:
    for r in _test_rotvecs(1):
        R = matrix_from_rotvec(r)
        np.testing.assert_allclose(R, Rotation.from_rotvec(r).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_exp_log_round_trip_at_random_rotations_including_near_pi() -> None:
    for r in _test_rotvecs(2):
        r_back = rotvec_from_matrix(matrix_from_rotvec(r))
        np.testing.assert_allclose(r_back, r, atol=1e-9)
    # away from π the round trip is at rounding level
    for r in _test_rotvecs(3):
        if np.linalg.norm(r) < 3.0:
            np.testing.assert_allclose(rotvec_from_matrix(matrix_from_rotvec(r)), r, atol=1e-14)


def test_log_at_exactly_pi_returns_an_angle_of_pi_that_maps_back() -> None:
    rng = np.random.default_rng(4)
    for u in [*_random_axes(rng, 10), np.array([1.0, 0, 0]), np.array([0, 0, 1.0])]:
        R = matrix_from_rotvec(math.pi * u)
        r = rotvec_from_matrix(R)
        assert np.linalg.norm(r) == pytest.approx(math.pi, abs=1e-9)
        assert abs(float(r @ u)) == pytest.approx(math.pi, abs=1e-9)  # ±u·π, both valid
        np.testing.assert_allclose(matrix_from_rotvec(r), R, atol=1e-12)


def test_log_takes_the_shortest_path() -> None:
    rng = np.random.default_rng(5)
    for u, theta in zip(
        _random_axes(rng, 20), rng.uniform(math.pi + 0.01, 2 * math.pi - 0.01, 20), strict=True
    ):
        r = rotvec_from_matrix(matrix_from_rotvec(theta * u))
        np.testing.assert_allclose(r, -(2 * math.pi - theta) * u, atol=1e-12)


def test_small_rotation_is_identity_plus_skew_to_second_order() -> None:
    r = np.array([1e-5, -2e-5, 3e-5])
    R = matrix_from_rotvec(r)
    np.testing.assert_allclose(R, np.eye(3) + skew(r), atol=1e-9)
    np.testing.assert_allclose(R, np.eye(3) + skew(r) + 0.5 * skew(r) @ skew(r), atol=1e-14)


def test_quaternion_round_trip_and_agreement_with_scipy_xyzw() -> None:
    rng = np.random.default_rng(6)
    quats = rng.normal(size=(50, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    quats = np.vstack(
        [quats, [[0, 0, 0, 1.0], [1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0.7071068, 0.7071068]]]
    )
    for q in quats:
        q = q / np.linalg.norm(q)
        R = matrix_from_quat(q)
        np.testing.assert_allclose(R, Rotation.from_quat(q).as_matrix(), atol=1e-14)
        q_back = quat_from_matrix(R)
        assert q_back[3] >= 0.0
        sign = 1.0 if q[3] >= 0 else -1.0
        if q[3] == 0.0:  # w = 0: q and -q are both canonical
            sign = float(np.sign(q_back @ q))
        np.testing.assert_allclose(q_back, sign * q, atol=1e-14)


def test_quaternion_and_rotvec_conversions_agree() -> None:
    for r in _test_rotvecs(7):
        q = quat_from_rotvec(r)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(matrix_from_quat(q), matrix_from_rotvec(r), atol=1e-15)
        np.testing.assert_allclose(rotvec_from_quat(q), r, atol=1e-9)


def test_unnormalised_quaternion_is_normalised() -> None:
    q = np.array([0.1, -0.2, 0.3, 0.9])
    np.testing.assert_allclose(
        matrix_from_quat(3.0 * q), matrix_from_quat(q / np.linalg.norm(q)), atol=1e-15
    )


def test_positive_yaw_turns_x_toward_y_and_round_trips() -> None:
    np.testing.assert_allclose(yaw_matrix(math.pi / 2) @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)
    for yaw in np.linspace(-3.1, 3.1, 13):
        R = yaw_matrix(yaw)
        np.testing.assert_allclose(R, matrix_from_rotvec([0, 0, yaw]), atol=1e-15)
        assert yaw_from_matrix(R) == pytest.approx(yaw, abs=1e-15)


def test_yaw_of_a_tilted_rotation_is_its_zyx_euler_z_angle() -> None:
    R = Rotation.from_euler("ZYX", [0.7, 0.3, -0.2]).as_matrix()
    assert yaw_from_matrix(R) == pytest.approx(0.7, abs=1e-14)


def test_skew_is_the_cross_product() -> None:
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_allclose(skew(a), -skew(a).T, atol=0)


def test_malformed_inputs_raise_input_error() -> None:
    with pytest.raises(InputError, match="quat_xyzw"):
        matrix_from_quat([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="rotvec"):
        matrix_from_rotvec([1.0, 2.0])
    with pytest.raises(InputError, match="R"):
        rotvec_from_matrix(np.full((3, 3), np.nan))
