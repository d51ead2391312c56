"""Compiled (numba) code of :mod:`loadshare.safety.qp`: daqp's inputs from ``(z₀, A, b)``, the
same arithmetic as the numpy code it replaced (``tests/reference/qp_daqp_numpy.py``), to the bit;
and daqp's C solver called from compiled code (:func:`projection_by_daqp`)."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.io_types import FloatArray
from loadshare.safety._daqp_binding import (
    PROBLEM_WORDS,
    RESULT_EXIT_WORD,
    RESULT_WORDS,
    daqp_quadprog,
)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def daqp_inputs(z: FloatArray, A: FloatArray, b: FloatArray
                ) -> tuple[FloatArray, FloatArray, bool]:  # pragma: no cover (compiled)
    """(−z, the upper bounds, whether a zero row has b < 0).

    A zero row of A gives no constraint (upper bound 1e30) unless its b is negative (no solution);
    the other bounds are b capped at 1e30 (daqp's infinity); NaN stays NaN.
    """
    m, n = A.shape
    f = np.empty(n)
    for j in range(n):
        f[j] = -z[j]
    upper = np.empty(m)
    infeasible = False
    for i in range(m):
        zero = True
        for j in range(n):
            if A[i, j] != 0.0:
                zero = False
        v = b[i]
        if zero:
            infeasible = infeasible or v < 0.0
            upper[i] = 1e30
        else:
            upper[i] = 1e30 if v > 1e30 else v
    return f, upper, infeasible


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _still_alive(*arrays: object) -> None:  # pragma: no cover (compiled)
    """Nothing: a use that keeps its arguments allocated until this point of the caller."""


@numba.njit(cache=True, nogil=True, error_model="numpy")
def projection_by_daqp(f: FloatArray, A: FloatArray, upper: FloatArray, settings: NDArray[np.int64]
                       ) -> tuple[bool, FloatArray, FloatArray, int]:  # pragma: no cover (compiled)
    """``qp.solve_prepared`` in compiled code: daqp's ``daqp_quadprog`` called with the structs
    ``daqp.solve(eye(n), f, A, upper, −1e30, 0)`` fills (:mod:`loadshare.safety._daqp_binding`;
    only where its ``AVAILABLE``), so the same floats to the bit.

    Args:
        f: (n,) contiguous float64; A: (m, n) C-contiguous float64 rows; upper: (m,) contiguous
            float64 bounds; settings: ``_daqp_binding.SETTINGS``.

    Returns:
        (feasible (exit flag ≥ 1), the solution (``f`` when not feasible), the (m,) multipliers
        (empty when not feasible), iterations).
    """
    m, n = A.shape
    H = np.eye(n)
    lower = np.full(m, -1e30)
    sense = np.zeros(m, dtype=np.int32)
    x = np.empty(n)
    lam = np.empty(m)
    problem = np.zeros(PROBLEM_WORDS, dtype=np.int64)
    problem[0] = n | (m << 32)  # int n, int m
    problem[1] = 0  # int ms (no simple bounds)
    problem[2] = H.ctypes.data
    problem[3] = f.ctypes.data
    problem[4] = A.ctypes.data if m > 0 else 0
    problem[5] = upper.ctypes.data if m > 0 else 0
    problem[6] = lower.ctypes.data if m > 0 else 0
    problem[7] = sense.ctypes.data if m > 0 else 0
    # problem[8] break_points = NULL, problem[9]: int nh = 0, int problem_type = 0 (a QP)
    result = np.zeros(RESULT_WORDS, dtype=np.int64)
    result[0] = x.ctypes.data
    result[1] = lam.ctypes.data if m > 0 else 0
    daqp_quadprog(result.ctypes, problem.ctypes, settings.ctypes)
    # numba frees an array after its last use: the ones only the structs point into are used here
    _still_alive(H, lower, sense, problem)
    word = result[RESULT_EXIT_WORD]
    exitflag = word & 0xFFFFFFFF
    if exitflag >= 0x80000000:
        exitflag -= 0x100000000
    iterations = (word >> 32) & 0xFFFFFFFF
    if exitflag < 1:
        return False, f, np.zeros(0), iterations
    return True, x, lam, iterations
