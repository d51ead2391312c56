"""SO(3) helpers against closed forms and scipy's independent Rotation implementation.

The last section (formerly test_rotations_fast.py) checks the plain-float helpers against their
implementation before the per-step cost was cut (tests/reference/rotations_reference.py: each
conversion checked its input again and built an array). Every test feeds both the same seeded random
inputs — angles at, near and beyond 0 and π, matrices that are rotations only up to rounding,
matrices that are no rotation at all, quaternions of any norm, views and lists — and asserts
identical bits and identical errors.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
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
from reference.rotations_reference import (
    reference_matrix_from_quat,
    reference_matrix_from_rotvec,
    reference_quat_from_matrix,
    reference_quat_from_rotvec,
    reference_rotvec_from_matrix,
    reference_rotvec_from_quat,
    reference_yaw_from_matrix,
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


# --------------------------------------------------------------------------------------------------
# equal to the implementation they replaced, bit for bit (tests/reference/rotations_reference.py)
# --------------------------------------------------------------------------------------------------
FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------------
# the comparison with the reference: inputs
# --------------------------------------------------------------------------------------------------
def _rotvecs(seed: int) -> Iterator[FloatArray]:
    """Random axes at random angles, and every angle where a branch of the maths changes."""
    rng = np.random.default_rng(seed)
    special = [0.0, 5e-324, 1e-300, 1e-12, 1e-8, 9.999e-5, 1e-4, 1.0001e-4, 1e-3, 1.0]
    special += [math.pi - d for d in (1e-3, 1e-6, 1e-9, 1e-12, 1e-15, 0.0)]
    special += [math.pi + 1e-9, 4.0, 2 * math.pi, 7.5, 100.0, 1e6]
    angles = np.concatenate([rng.uniform(0.0, math.pi, 150), rng.uniform(0.0, 20.0, 50), special])
    for angle in angles:
        u = rng.normal(size=3)
        yield u / np.linalg.norm(u) * angle
    for i in range(3):  # along a frame axis, both signs, near 0 and π
        for angle in (0.0, 1e-9, 1e-4, 1.0, math.pi - 1e-9, math.pi, -math.pi):
            r = np.zeros(3)
            r[i] = angle
            yield r


def _matrices(seed: int) -> Iterator[ArrayLike]:
    """Rotations, rotations off by rounding (not orthonormal), exact half turns, and non-rotations."""
    rng = np.random.default_rng(seed)
    for r in _rotvecs(seed):
        R = reference_matrix_from_rotvec(r)
        yield R
        yield R + rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-16, -9)  # non-orthonormal
        yield (R * (1.0 + 1e-15)).tolist()  # a list, scaled by rounding
    for _ in range(3):  # exact half turns: Shepperd's diagonal branches
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        yield 2.0 * np.outer(u, u) - np.eye(3)
    for d in ((1, -1, -1), (-1, 1, -1), (-1, -1, 1), (1, 1, 1), (-1, -1, -1), (0, 0, 0)):
        yield np.diag(np.array(d, dtype=float))
    yield np.eye(3, dtype=np.int64)  # integers
    for _ in range(100):  # any finite matrix, at any scale
        yield rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-300, 150)
    T = np.eye(4)
    T[:3, :3] = reference_matrix_from_rotvec([0.3, -0.2, 2.9])
    yield T[:3, :3]  # a non-contiguous view, as the controller passes


def _quats(seed: int) -> Iterator[ArrayLike]:
    rng = np.random.default_rng(seed)
    for _ in range(200):
        q = rng.normal(size=4)
        yield q * 10.0 ** rng.uniform(-6, 6)
    yield from ([0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, -1.0], [1.0, 0.0, 0.0, 0.0], [0, 0, 1, 0])
    yield from ([1e-310, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1e-11], [1e-200, 1e-200, 0.0, -1.0])
    yield np.array([0.5, 0.5, 0.5, 0.5])[::-1]  # a negatively strided view


def _same_bits(new: object, ref: object) -> bool:
    if isinstance(ref, float):
        return isinstance(new, float) and np.float64(new).tobytes() == np.float64(ref).tobytes()
    assert isinstance(new, np.ndarray) and isinstance(ref, np.ndarray)
    return new.dtype == ref.dtype and new.shape == ref.shape and new.tobytes() == ref.tobytes()


def _outcome(f: Callable[[ArrayLike], object], value: ArrayLike) -> object:
    """The result of ``f(value)``, or the type and message of what it raised."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the reference's overflow warnings
            return f(value)
    except (InputError, ValueError, TypeError) as exc:
        return (type(exc), str(exc))


# --------------------------------------------------------------------------------------------------
# the comparison with the reference: tests
# --------------------------------------------------------------------------------------------------
def test_exp_of_every_test_rotation_vector_equals_the_reference_bit_for_bit() -> None:
    for r in _rotvecs(11):
        for new, ref in (
            (matrix_from_rotvec, reference_matrix_from_rotvec),
            (quat_from_rotvec, reference_quat_from_rotvec),
        ):
            assert _same_bits(new(r), ref(r)), (new.__name__, r.tolist())


def test_log_of_rotations_near_rotations_and_non_rotations_equals_the_reference_bit_for_bit() -> (
    None
):
    for R in _matrices(12):
        for new, ref in (
            (rotvec_from_matrix, reference_rotvec_from_matrix),
            (quat_from_matrix, reference_quat_from_matrix),
            (yaw_from_matrix, reference_yaw_from_matrix),
        ):
            assert _same_bits(new(R), ref(R)), (new.__name__, np.asarray(R).tolist())


def test_quaternion_conversions_at_any_norm_and_sign_equal_the_reference_bit_for_bit() -> None:
    for q in _quats(13):
        for new, ref in (
            (matrix_from_quat, reference_matrix_from_quat),
            (rotvec_from_quat, reference_rotvec_from_quat),
        ):
            assert _same_bits(new(q), ref(q)), (new.__name__, np.asarray(q).tolist())


def test_the_round_trips_the_controller_runs_equal_the_reference_bit_for_bit() -> None:
    # the controller's X_des: exp of the virtual error times R_eq, then log against the measurement
    rng = np.random.default_rng(14)
    R_eq = reference_matrix_from_quat([0.0, 0.7071067811865476, 0.0, 0.7071067811865476])
    for r in _rotvecs(15):
        R_meas = reference_matrix_from_rotvec(r + rng.normal(size=3) * 1e-3)
        new = rotvec_from_matrix(matrix_from_rotvec(r) @ R_eq @ R_meas.T)
        ref = reference_rotvec_from_matrix(reference_matrix_from_rotvec(r) @ R_eq @ R_meas.T)
        assert _same_bits(new, ref), r.tolist()


@pytest.mark.parametrize(
    ("new", "ref", "value"),
    [
        (matrix_from_rotvec, reference_matrix_from_rotvec, [0.0, 1.0]),
        (matrix_from_rotvec, reference_matrix_from_rotvec, [0.0, math.nan, 1.0]),
        (matrix_from_rotvec, reference_matrix_from_rotvec, [0.0, math.inf, 1.0]),
        (matrix_from_rotvec, reference_matrix_from_rotvec, ["a", 0.0, 1.0]),
        (matrix_from_rotvec, reference_matrix_from_rotvec, None),
        (matrix_from_rotvec, reference_matrix_from_rotvec, [1e200, 0.0, 0.0]),  # θ overflows
        (quat_from_rotvec, reference_quat_from_rotvec, np.zeros((3, 1))),
        (quat_from_rotvec, reference_quat_from_rotvec, [1e200, 0.0, 0.0]),
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.eye(4)),
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.eye(3).ravel()),
        (rotvec_from_matrix, reference_rotvec_from_matrix, 1.0),
        (rotvec_from_matrix, reference_rotvec_from_matrix, [[1, 0, 0], [0, 1, 0], [0, 0, "x"]]),
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.diag([1.0, math.nan, 1.0])),
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.diag([1.0, 1.0, -math.inf])),
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.full((3, 3), 1e308)),  # overflows
        (rotvec_from_matrix, reference_rotvec_from_matrix, np.full((3, 3), -1.7e308)),
        (quat_from_matrix, reference_quat_from_matrix, np.zeros((2, 3))),
        (yaw_from_matrix, reference_yaw_from_matrix, np.full((3, 3), math.nan)),
        (matrix_from_quat, reference_matrix_from_quat, [0.0, 0.0, 0.0, 0.0]),
        (matrix_from_quat, reference_matrix_from_quat, np.array([1e-13, 0.0, 0.0, 0.0])),
        (matrix_from_quat, reference_matrix_from_quat, [0.0, 0.0, 1.0]),
        (matrix_from_quat, reference_matrix_from_quat, [0.0, 0.0, math.nan, 1.0]),
        (rotvec_from_quat, reference_rotvec_from_quat, [0.0, 0.0, 0.0, 0.0]),
        (rotvec_from_quat, reference_rotvec_from_quat, "quat"),
    ],
)
def test_bad_and_overflowing_inputs_fail_with_the_reference_error_and_message(
    new: Callable[[ArrayLike], object], ref: Callable[[ArrayLike], object], value: ArrayLike
) -> None:
    got, expected = _outcome(new, value), _outcome(ref, value)
    if isinstance(expected, tuple):
        assert got == expected
    else:
        assert _same_bits(got, expected)


def test_the_compiled_float_maths_equals_its_python_to_the_bit() -> None:
    """rotations runs the float maths of _rotation_kernels as Python (``py_func``); the controller's
    grasp error runs it compiled. Both give the same floats on random rotations, near θ = 0 and π
    and on every branch of Shepperd's method."""
    from loadshare import _rotation_kernels as k

    rng = np.random.default_rng(77)
    branches = set()
    for i in range(3000):
        scale = [1e-9, 1e-5, 1e-3, 1.0, math.pi - 1e-7, 3.0][i % 6]
        r = rng.normal(size=3)
        r *= scale / np.linalg.norm(r)
        x, y, z = r.tolist()
        q = k.quat_of_rotvec(x, y, z)
        assert q == k.quat_of_rotvec.py_func(x, y, z)
        n, u = k.unit_quat(*q)
        assert (n, u) == k.unit_quat.py_func(*q)
        M = k.matrix_of_unit_quat(*u)
        assert np.array_equal(M, k.matrix_of_unit_quat.py_func(*u))
        entries = M.ravel().tolist()
        qm = k.quat_of_matrix(*entries)
        assert qm == k.quat_of_matrix.py_func(*entries)
        assert np.array_equal(k.rotvec_of_unit_quat(*qm), k.rotvec_of_unit_quat.py_func(*qm))
        tr = entries[0] + entries[4] + entries[8]
        branches.add(-1 if tr >= max(entries[0], entries[4], entries[8])
                     else int(np.argmax([entries[0], entries[4], entries[8]])))
    assert branches == {-1, 0, 1, 2}
