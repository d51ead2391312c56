"""The compiled planar transforms round exactly as numpy's (N, 2) @ (2, 2) (issue 16)."""

from __future__ import annotations

import math

import numpy as np

from loadshare._blas_kernels import points_from_frame, points_in_frame

SIZES = (*range(1, 41), 100, 101, 1000, 1001, 3000, 3001)


def _rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def test_points_in_and_from_a_frame_equal_numpy_to_the_bit_at_every_size() -> None:
    rng = np.random.default_rng(16)
    for n in SIZES:
        for _ in range(20):
            pts = rng.uniform(-12.0, 12.0, (n, 2))
            origin = rng.uniform(-5.0, 5.0, 2)
            R = _rotation(float(rng.uniform(-math.pi, math.pi)))
            if rng.random() < 0.5:
                R = R.T.copy()  # the other handedness used at some call sites
            args = (float(origin[0]), float(origin[1]), *(float(v) for v in R.ravel()))
            out = np.empty_like(pts)
            points_in_frame(pts, *args, out)
            assert np.array_equal(out, (pts - origin) @ R), n
            points_from_frame(pts, *args, out)
            assert np.array_equal(out, origin + pts @ R), n


def test_the_transforms_are_rotations_about_the_origin() -> None:
    # what the loops compute, independent of rounding: distances kept, a point mapped back
    rng = np.random.default_rng(3)
    pts = rng.uniform(-3.0, 3.0, (50, 2))
    yaw = 0.7
    R = _rotation(yaw)
    there, back = np.empty_like(pts), np.empty_like(pts)
    points_in_frame(pts, 1.0, -2.0, *(float(v) for v in R.ravel()), there)
    points_from_frame(there, 1.0, -2.0, *(float(v) for v in R.T.ravel()), back)
    assert np.allclose(back, pts, atol=1e-14)
    assert np.allclose(np.hypot(*there.T), np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 2.0), atol=1e-14)
    # the unit x axis of the world seen from a frame turned by yaw: (cos yaw, −sin yaw)
    one = np.empty((1, 2))
    points_in_frame(np.array([[2.0, -2.0]]), 1.0, -2.0, *(float(v) for v in R.ravel()), one)
    assert np.allclose(one[0], [math.cos(yaw), -math.sin(yaw)], atol=1e-15)


def test_the_planar_pose_of_a_product_equals_numpys_product_to_the_bit() -> None:
    from scipy.spatial.transform import Rotation

    from loadshare._blas_kernels import planar_pose_of_product
    from loadshare.obstacles.field_model import planar_pose_of

    rng = np.random.default_rng(44)
    for _ in range(500):
        A, B = np.eye(4), np.eye(4)
        for T in (A, B):
            T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
            T[:3, 3] = rng.uniform(-1.5, 1.5, 3)
        expected = planar_pose_of(A @ B)
        assert np.array_equal(np.array(planar_pose_of_product(A, B)), expected)


def test_the_3x3_products_equal_numpys_to_the_bit() -> None:
    """``A @ B`` and ``A @ T[:3, :3].T`` (T a 4×4 pose, as the controller's grasp error takes it)
    over six decades of magnitude; the products written plainly differ on most inputs."""
    from loadshare._blas_kernels import product3

    rng = np.random.default_rng(45)
    plain_differs = 0
    for _ in range(3000):
        A = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3, (3, 3))
        B = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3, (3, 3))
        T = rng.normal(size=(4, 4)) * 10.0 ** rng.uniform(-3, 3, (4, 4))
        assert np.array_equal(product3(A, B, False), A @ B)
        assert np.array_equal(product3(A, T, True), A @ T[:3, :3].T)
        plain = np.array([[sum(A[i, k] * B[k, j] for k in range(3)) for j in range(3)]
                          for i in range(3)])
        plain_differs += not np.array_equal(plain, A @ B)
    assert plain_differs > 1000


def test_the_largest_row_excess_equals_numpys_max_of_the_product() -> None:
    from loadshare._blas_kernels import max_row_excess

    rng = np.random.default_rng(21)
    for m in (*range(1, 40), 200, 1001):
        for _ in range(20):
            A = rng.uniform(-2.0, 2.0, (m, 3))
            b = rng.uniform(-0.5, 0.5, m)
            x = rng.uniform(-1.0, 1.0, 3)
            assert max_row_excess(A, b, x) == float(np.max(A @ x - b)), m
            # the product itself, entry by entry: the excess of each row alone (b = 0 elsewhere)
            i = int(rng.integers(0, m))
            only = np.full(m, np.inf)
            only[i] = 0.0
            assert max_row_excess(A, only, x) == float((A @ x)[i])
    A = np.ones((3, 3))
    assert math.isnan(max_row_excess(A, np.array([0.0, np.nan, 0.0]), np.ones(3)))
