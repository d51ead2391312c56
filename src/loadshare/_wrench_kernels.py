"""Compiled (numba) step of :mod:`loadshare.wrench`: one reading through bias, payload gravity,
saturation, the adjoint, the deadband and the low-pass in one call.

The arithmetic of the Python-float pipeline it replaced (issue 16, session 16; kept in
``tests/reference/wrench_floats.py``), in the same order, to the bit: every sum is written out left
to right as the Python wrote it (``math.sqrt`` of ``x·x + y·y + z·z`` for the deadband's norm, as
Python 3.11's ``sum`` adds a list of floats), ``math.expm1`` is the C library's as in CPython, and
``max(dt, 0)`` keeps Python's rule (:func:`~loadshare._exact_math_kernels.py_max`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._exact_math_kernels import py_max
from loadshare.io_types import FloatArray

# the constants of one pipeline, one float64 array (what WrenchPipeline.__init__ sets once)
K_WEIGHT = 0  # m g [N]
K_COM = 1  # 1..3: the payload's centre of mass in ft_sensor [m]
K_LIMITS = 4  # 4..9: the saturation limits [N, N, N, N·m, N·m, N·m]
K_DEADBAND_FORCE = 10  # [N]
K_DEADBAND_TORQUE = 11  # [N·m]
K_CUTOFF = 12  # the low-pass cutoff [Hz] (0: off)
N_CONSTS = 13

# codes of wrench_step
OK = 0
NOT_FINITE = 1  # the reading has NaN or Inf
SATURATED = 2  # beyond the saturation limit on some axis


@numba.njit(cache=True, nogil=True, error_model="numpy")
def deadband(v: FloatArray, width: float) -> FloatArray:  # pragma: no cover (compiled)
    """``v · max(0, |v| − width) / |v|`` (a new array): the norm shrunk by ``width``, the
    direction kept, zero inside the band."""
    s = 0.0
    for x in v:
        s += x * x
    n = math.sqrt(s)
    out = np.zeros(v.shape[0])
    if n <= width:
        return out
    k = (n - width) / n
    for i in range(v.shape[0]):
        out[i] = v[i] * k
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def gravity_ft(R: FloatArray, consts: FloatArray) -> FloatArray:  # pragma: no cover (compiled)
    """The payload's weight in ``ft_sensor`` axes about its origin: ``(f, c × f)`` with
    ``f = Rᵀ (0, 0, −m g)``, −m g times the third row of R."""
    w = -consts[K_WEIGHT]
    f0, f1, f2 = w * R[2, 0], w * R[2, 1], w * R[2, 2]
    c0, c1, c2 = consts[K_COM], consts[K_COM + 1], consts[K_COM + 2]
    return np.array((f0, f1, f2, c1 * f2 - c2 * f1, c2 * f0 - c0 * f2, c0 * f1 - c1 * f0))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def wrench_step(w: FloatArray, R: FloatArray, r: FloatArray, dt: float, bias: FloatArray,
                filtered: FloatArray, consts: FloatArray
                ) -> tuple[int, FloatArray, FloatArray, FloatArray,
                           FloatArray]:  # pragma: no cover (compiled)
    """One reading ``w`` (6,) with the sensor's rotation ``R`` (3, 3) and lever ``r`` (3,) in
    ``base_link`` (both finite) and a finite ``dt`` [s].

    Returns:
        (code: OK, NOT_FINITE or SATURATED; the filtered F_ext at the grasp (6,), the compensated
        reading (6,), the deadbanded one before the low-pass (6,), the low-pass's new state (6,)
        (``filtered`` itself unless OK with the low-pass on)). Unless OK, only the compensated
        reading is meaningful.
    """
    g = gravity_ft(R, consts)
    compensated = np.empty(6)
    for i in range(6):
        compensated[i] = w[i] - bias[i] - g[i]
    for i in range(6):
        if not math.isfinite(w[i]):
            return NOT_FINITE, filtered, compensated, filtered, filtered
    for i in range(6):
        if consts[K_LIMITS + i] < abs(w[i]):
            return SATURATED, filtered, compensated, filtered, filtered
    # f_c = R f_s, m_c = R m_s + r × f_c
    fs0, fs1, fs2, ms0, ms1, ms2 = (compensated[0], compensated[1], compensated[2],
                                    compensated[3], compensated[4], compensated[5])
    fx = R[0, 0] * fs0 + R[0, 1] * fs1 + R[0, 2] * fs2
    fy = R[1, 0] * fs0 + R[1, 1] * fs1 + R[1, 2] * fs2
    fz = R[2, 0] * fs0 + R[2, 1] * fs1 + R[2, 2] * fs2
    px, py, pz = r[0], r[1], r[2]
    m_c = np.array((
        R[0, 0] * ms0 + R[0, 1] * ms1 + R[0, 2] * ms2 + (py * fz - pz * fy),
        R[1, 0] * ms0 + R[1, 1] * ms1 + R[1, 2] * ms2 + (pz * fx - px * fz),
        R[2, 0] * ms0 + R[2, 1] * ms1 + R[2, 2] * ms2 + (px * fy - py * fx),
    ))
    unfiltered = np.empty(6)
    unfiltered[:3] = deadband(np.array((fx, fy, fz)), consts[K_DEADBAND_FORCE])
    unfiltered[3:] = deadband(m_c, consts[K_DEADBAND_TORQUE])
    cutoff = consts[K_CUTOFF]
    if not cutoff > 0.0:
        return OK, unfiltered.copy(), compensated, unfiltered, filtered
    alpha = -math.expm1(-2.0 * math.pi * cutoff * py_max(dt, 0.0))
    state = np.empty(6)
    for i in range(6):
        state[i] = filtered[i] + alpha * (unfiltered[i] - filtered[i])
    return OK, state.copy(), compensated, unfiltered, state
