"""Compiled (numba) Python ``math`` functions whose numba builtins round otherwise, and Python's
``min`` and ``max`` of two floats.

``math.hypot`` in CPython is not the C library's ``hypot``: since Python 3.8 it computes the norm
with lossless scaling, exact squares and a final differential correction (``vector_norm`` in
``Modules/mathmodule.c``), and it differs from libm's (numba's ``math.hypot``, numpy's
``np.hypot``) in the last bit on about 0.6 % of random pairs. The control cycle's plain-float code
(the base limits, the safety filter's stopping distances) calls ``math.hypot``, so a compiled port
of that code needs CPython's algorithm: :func:`hypot` is CPython 3.11's ``vector_norm`` for two
coordinates, step for step (the exact product ``dl_mul`` by Dekker's splitting, which gives the
same pair as CPython's fused multiply-add form; both are exact). ``tests/test_exact_math_kernels.py``
checks it against ``math.hypot`` on random, huge, subnormal and special inputs: on an interpreter
whose algorithm differs those tests fail and say so.
"""

from __future__ import annotations

import math

import numba

_DBL_MIN = 2.2250738585072014e-308  # the smallest normal double
_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp's splitting constant


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _exact_product(x: float, y: float) -> tuple[float, float]:  # pragma: no cover (compiled)
    """(hi, lo) with hi = fl(x·y) and hi + lo = x·y exactly (Dekker's mul12)."""
    hi = x * y
    c = _SPLIT * x
    xh = c - (c - x)
    xl = x - xh
    c = _SPLIT * y
    yh = c - (c - y)
    yl = y - yh
    lo = ((xh * yh - hi) + xh * yl + xl * yh) + xl * yl
    return hi, lo


@numba.njit(cache=True, nogil=True, error_model="numpy")
def hypot(x: float, y: float) -> float:  # pragma: no cover (compiled)
    """``math.hypot(x, y)`` of CPython 3.11, to the bit (module docstring)."""
    a = abs(x)
    b = abs(y)
    big = max(a, b)
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if big == 0.0:
        return 0.0
    post = 1.0
    _, max_e = math.frexp(big)
    if max_e < -1023:  # subnormal: CPython rescales by DBL_MIN and recurses once
        a, b, big, post = a / _DBL_MIN, b / _DBL_MIN, big / _DBL_MIN, _DBL_MIN
        _, max_e = math.frexp(big)
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (a, b):
        v = v * scale  # lossless
        hi, lo = _exact_product(v, v)
        s = csum + hi  # fast two-sum, |csum| ≥ |hi|
        frac2 += hi - (s - csum)
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _exact_product(-h, h)
    s = csum + hi
    frac2 += hi - (s - csum)
    csum = s
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)  # the differential correction
    return post * (h / scale)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def py_max(a: float, b: float) -> float:  # pragma: no cover (compiled)
    """Python's ``max(a, b)`` of two floats: ``a`` unless ``b > a`` (its rule for NaN and for
    signed zeros too; numba's ``max`` need not keep them)."""
    return b if b > a else a


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def py_min(a: float, b: float) -> float:  # pragma: no cover (compiled)
    """Python's ``min(a, b)`` of two floats: ``a`` unless ``b < a``."""
    return b if b < a else a
