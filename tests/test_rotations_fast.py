"""The plain-float SO(3) helpers equal the implementation they replaced, bit for bit.

The ``reference_*`` functions below are :mod:`loadshare.rotations` before the per-step cost was cut
(each conversion checked its input again and built an array), copied unchanged apart from their
names. Every test feeds both the same seeded random inputs — angles at, near and beyond 0 and π,
matrices that are rotations only up to rounding, matrices that are no rotation at all, quaternions
of any norm, views and lists — and asserts identical bits and identical errors.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

from loadshare.arrays import all_finite
from loadshare.arrays import finite_vector as _vector
from loadshare.errors import InputError
from loadshare.rotations import (
    matrix_from_quat,
    matrix_from_rotvec,
    quat_from_matrix,
    quat_from_rotvec,
    rotvec_from_matrix,
    rotvec_from_quat,
    yaw_from_matrix,
)

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------------
# reference: the implementation before the plain-float rewrite (unchanged but for the names)
# --------------------------------------------------------------------------------------------------
def _reference_matrix3(name: str, value: ArrayLike) -> FloatArray:
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape != (3, 3) or not all_finite(out):
        raise InputError(f"{name} = {value!r}: must be a finite 3×3 matrix")
    return out


def _reference_unit_quat(quat_xyzw: ArrayLike) -> list[float]:
    q = _vector("quat_xyzw", quat_xyzw, 4).tolist()
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 1e-12:
        raise InputError(f"quat_xyzw = {quat_xyzw!r}: must have a non-zero norm")
    return [v / n for v in q]


def reference_matrix_from_quat(quat_xyzw: ArrayLike) -> FloatArray:
    x, y, z, w = _reference_unit_quat(quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def reference_quat_from_matrix(R: ArrayLike) -> FloatArray:
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = _reference_matrix3("R", R).tolist()
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4]
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        q = [s / 4, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 - m00 + m11 - m22, 0.0))
        q = [(m01 + m10) / s, s / 4, (m12 + m21) / s, (m02 - m20) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 - m00 - m11 + m22, 0.0))
        q = [(m02 + m20) / s, (m12 + m21) / s, s / 4, (m10 - m01) / s]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    out = np.array(q) / n
    return -out if out[3] < 0.0 else out


def reference_quat_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    x, y, z = _vector("rotvec", rotvec, 3).tolist()
    theta = math.sqrt(x * x + y * y + z * z)
    k = math.sin(0.5 * theta) / theta if theta > 1e-4 else 0.5 - theta * theta / 48.0
    return np.array([k * x, k * y, k * z, math.cos(0.5 * theta)])


def reference_rotvec_from_quat(quat_xyzw: ArrayLike) -> FloatArray:
    x, y, z, w = _reference_unit_quat(quat_xyzw)
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-300:
        return np.zeros(3)
    k = 2.0 * math.atan2(s, w) / s
    return np.array([k * x, k * y, k * z])


def reference_matrix_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    return reference_matrix_from_quat(reference_quat_from_rotvec(rotvec))


def reference_rotvec_from_matrix(R: ArrayLike) -> FloatArray:
    return reference_rotvec_from_quat(reference_quat_from_matrix(R))


def reference_yaw_from_matrix(R: ArrayLike) -> float:
    m = _reference_matrix3("R", R)
    return math.atan2(float(m[1, 0]), float(m[0, 0]))


# --------------------------------------------------------------------------------------------------
# inputs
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
# tests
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
