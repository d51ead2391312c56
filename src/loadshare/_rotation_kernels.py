"""The float maths of :mod:`loadshare.rotations`, written once for Python and for compiled code.

Each function takes and returns plain floats (or one small array) and calls nothing but ``math``
and builtins, so the same source runs as Python (``rotations`` calls their ``py_func``: its public
functions check their input, call these, and raise the errors) and compiled, inside kernels that
must give the Python's floats to the bit (:func:`loadshare._controller_kernels.desired_pose_error`).
Compiled, ``math.sin``, ``math.cos``, ``math.atan2`` and ``math.sqrt`` are the C library's, as in
CPython, and nothing is fused or reordered (numba's default), so both give the same floats
(``tests/test_rotations.py`` compares them on random rotations).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare.io_types import FloatArray

Quat = tuple[float, float, float, float]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def unit_quat(x: float, y: float, z: float, w: float) -> tuple[float, Quat]:  # pragma: no cover
    """(the norm, the quaternion divided by it); below a norm of 1e-12, which the callers refuse,
    the quaternion as given."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-12:
        return n, (x, y, z, w)
    return n, (x / n, y / n, z / n, w / n)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def matrix_of_unit_quat(x: float, y: float, z: float, w: float) -> FloatArray:  # pragma: no cover
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    xw, yw, zw = x * w, y * w, z * w
    return np.array(
        (
            1 - 2 * (yy + zz), 2 * (xy - zw), 2 * (xz + yw),
            2 * (xy + zw), 1 - 2 * (xx + zz), 2 * (yz - xw),
            2 * (xz - yw), 2 * (yz + xw), 1 - 2 * (xx + yy),
        )
    ).reshape(3, 3)  # fmt: skip


@numba.njit(cache=True, nogil=True, error_model="numpy")
def quat_of_matrix(m00: float, m01: float, m02: float, m10: float, m11: float, m12: float,
                   m20: float, m21: float, m22: float) -> Quat:  # pragma: no cover
    """Shepperd's method (largest of trace and diagonal), normalised, ``w >= 0``."""
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4)
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        q = (s / 4, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 - m00 + m11 - m22, 0.0))
        q = ((m01 + m10) / s, s / 4, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - m00 - m11 + m22, 0.0))
        q = ((m02 + m20) / s, (m12 + m21) / s, s / 4, (m10 - m01) / s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    x, y, z, w = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return (-x, -y, -z, -w) if w < 0.0 else (x, y, z, w)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def quat_of_rotvec(x: float, y: float, z: float) -> Quat:  # pragma: no cover
    """The unit quaternion of the rotation vector (x, y, z) [rad] (norm 1 to rounding)."""
    theta = math.sqrt(x * x + y * y + z * z)
    # sin(θ/2)/θ; its Taylor series below 1e-4 rad is exact to rounding (next term θ⁴/3840)
    k = math.sin(0.5 * theta) / theta if theta > 1e-4 else 0.5 - theta * theta / 48.0
    return k * x, k * y, k * z, math.cos(0.5 * theta)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def rotvec_of_unit_quat(x: float, y: float, z: float, w: float) -> FloatArray:  # pragma: no cover
    """The rotation vector [rad] of a unit quaternion, the shortest way (angle in [0, π])."""
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-300:
        return np.zeros(3)
    k = 2.0 * math.atan2(s, w) / s
    return np.array((k * x, k * y, k * z))
