"""Test-only: the SO(3) helpers of :mod:`loadshare.rotations` before the per-step cost was cut (each
conversion checked its input again and built an array), copied unchanged apart from their names;
``tests/test_rotations.py`` checks the plain-float helpers against them bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.arrays import all_finite
from loadshare.arrays import finite_vector as _vector
from loadshare.errors import InputError

FloatArray = NDArray[np.float64]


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
