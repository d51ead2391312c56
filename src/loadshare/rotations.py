"""Small exact SO(3) helpers: rotation vector, quaternion (x, y, z, w), matrix, yaw.

Conventions: a rotation matrix ``R_a_b`` maps vectors from frame ``b`` to frame ``a``; a rotation
vector ``r = θ·u`` is the axis ``u`` scaled by the angle ``θ`` [rad]; quaternions are ordered
(x, y, z, w) as in ROS messages. Everything goes through the unit quaternion, which keeps both
directions accurate to rounding near θ = 0 (no 0/0) and near θ = π (no arccos of ≈ −1).

The maths runs on Python floats (the ``_..._of_...`` helpers, one per conversion, written once in
:mod:`loadshare._rotation_kernels` for Python and compiled code); the public functions check their
input, call them, and build the array once. The two compositions the
control cycle calls (:func:`matrix_from_rotvec`, :func:`rotvec_from_matrix`) pass the intermediate
quaternion along as floats instead of checking it again: it comes from this module.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from loadshare import _rotation_kernels as _kernels
from loadshare.arrays import FloatArray
from loadshare.arrays import finite_vector as _vector
from loadshare.errors import InputError

Quat = tuple[float, float, float, float]

# The float maths, one source for Python and compiled code (_rotation_kernels); here as Python.
_unit_quat_of = _kernels.unit_quat.py_func
_matrix_of_unit_quat = _kernels.matrix_of_unit_quat.py_func
_quat_of_matrix_entries = _kernels.quat_of_matrix.py_func
_quat_of_rotvec = _kernels.quat_of_rotvec.py_func
_rotvec_of_unit_quat = _kernels.rotvec_of_unit_quat.py_func


def _matrix3(name: str, value: ArrayLike) -> list[list[float]]:
    """``value`` as the rows of a finite 3×3 matrix, in Python floats."""
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape == (3, 3):
        rows: list[list[float]] = out.tolist()
        if all(map(math.isfinite, (*rows[0], *rows[1], *rows[2]))):
            return rows
    raise InputError(f"{name} = {value!r}: must be a finite 3×3 matrix")


def _unit(q: tuple[float, ...] | list[float], quat_xyzw: object) -> Quat:
    """``q`` divided by its norm; ``quat_xyzw`` is what the caller was given (for the message)."""
    n, unit = _unit_quat_of(q[0], q[1], q[2], q[3])
    if n < 1e-12:
        raise InputError(f"quat_xyzw = {quat_xyzw!r}: must have a non-zero norm")
    return unit


def _unit_quat(quat_xyzw: ArrayLike) -> Quat:
    return _unit(_vector("quat_xyzw", quat_xyzw, 4).tolist(), quat_xyzw)


def _quat_of_matrix(rows: list[list[float]]) -> Quat:
    return _quat_of_matrix_entries(*rows[0], *rows[1], *rows[2])


def skew(v: ArrayLike) -> FloatArray:
    """The cross-product matrix ``[v]×`` with ``skew(v) @ w == v × w``.

    Args:
        v: (3,) vector.

    Returns:
        (3, 3) skew-symmetric matrix.
    """
    x, y, z = _vector("v", v, 3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def matrix_from_quat(quat_xyzw: ArrayLike) -> FloatArray:
    """Rotation matrix of a quaternion (x, y, z, w); the quaternion is normalised first.

    Args:
        quat_xyzw: (4,) quaternion, any non-zero norm.

    Returns:
        (3, 3) rotation matrix.

    Raises:
        InputError: if the quaternion is not 4 finite numbers or has (near) zero norm.
    """
    return _matrix_of_unit_quat(*_unit_quat(quat_xyzw))


def quat_from_matrix(R: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, with ``w >= 0`` (the shortest path).

    Uses Shepperd's method (largest of trace and diagonal) for accuracy at every angle.

    Args:
        R: (3, 3) rotation matrix.

    Returns:
        (4,) unit quaternion (x, y, z, w), ``w >= 0``.
    """
    return np.array(_quat_of_matrix(_matrix3("R", R)))


def quat_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation vector (the exponential map).

    Args:
        rotvec: (3,) rotation vector [rad].

    Returns:
        (4,) unit quaternion (x, y, z, w).
    """
    return np.array(_quat_of_rotvec(*_vector("rotvec", rotvec, 3).tolist()))


def rotvec_from_quat(quat_xyzw: ArrayLike) -> FloatArray:
    """Rotation vector of a quaternion (x, y, z, w), shortest path: angle in [0, π].

    Args:
        quat_xyzw: (4,) quaternion, any non-zero norm.

    Returns:
        (3,) rotation vector [rad] with norm <= π.
    """
    return _rotvec_of_unit_quat(*_unit_quat(quat_xyzw))


def matrix_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Rotation matrix of a rotation vector (exp of so(3)).

    Args:
        rotvec: (3,) rotation vector [rad].

    Returns:
        (3, 3) rotation matrix.
    """
    # A finite rotation vector gives a finite quaternion of norm ≈ 1 (an infinite angle makes
    # math.sin raise), so the quaternion is not checked again; normalising it keeps the rounding
    # of matrix_from_quat(quat_from_rotvec(rotvec)).
    q = _quat_of_rotvec(*_vector("rotvec", rotvec, 3).tolist())
    return _matrix_of_unit_quat(*_unit(q, q))


def rotvec_from_matrix(R: ArrayLike) -> FloatArray:
    """Rotation vector of a rotation matrix (log of SO(3)), shortest path: angle in [0, π].

    At exactly π both ``±θu`` are valid; the one returned is fixed by Shepperd's branch.

    Args:
        R: (3, 3) rotation matrix.

    Returns:
        (3,) rotation vector [rad] with norm <= π.
    """
    q = _quat_of_matrix(_matrix3("R", R))
    if not all(map(math.isfinite, q)):  # entries so large that Shepperd's sums overflow
        return rotvec_from_quat(np.array(q))  # raises the InputError naming quat_xyzw
    return _rotvec_of_unit_quat(*_unit(q, q))


def yaw_matrix(yaw_rad: float) -> FloatArray:
    """Rotation about z by ``yaw_rad`` (REP 103: positive turns x toward y, to the left).

    Args:
        yaw_rad: angle [rad].

    Returns:
        (3, 3) rotation matrix.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_from_matrix(R: ArrayLike) -> float:
    """Yaw [rad] in [−π, π] of a rotation matrix (the z angle of its z-y-x Euler decomposition).

    Args:
        R: (3, 3) rotation matrix.

    Returns:
        yaw [rad].
    """
    rows = _matrix3("R", R)
    return math.atan2(rows[1][0], rows[0][0])
