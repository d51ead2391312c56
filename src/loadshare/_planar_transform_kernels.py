"""Compiled (numba) planar point transforms that round exactly as the numpy code they replace.

The controller's glue moves point sets between frames with ``(P − o) @ R`` and ``o + P @ R``, an
(N, 2) array by a (2, 2) one. numpy hands that product to its BLAS, whose kernels accumulate with
fused multiply-adds: for N ≥ 2 every entry is ``fma(p₁, r₁ⱼ, p₀ r₀ⱼ)`` (the first product rounded,
the second added to it in one rounding); for N = 1 numpy takes another path, the plain
``p₀ r₀ⱼ + p₁ r₁ⱼ`` with both products rounded. A compiled loop that writes ``p₀ r₀ⱼ + p₁ r₁ⱼ``
therefore differs from numpy in the last bit on about half of the points, and so did every earlier
attempt to compile this glue (numba's ``fastmath={"contract"}`` fuses the other product). Here the
fused step is asked for explicitly (:func:`fma`, LLVM's ``llvm.fma.f64``, correctly rounded on any
CPU), so these loops give numpy's result to the bit; ``tests/test_planar_transform_kernels.py``
checks that on random inputs of every size from 1 to 40 and a few thousand, and the controller's
recordings are compared to the bit before and after (``tests/reference/``).
"""

from __future__ import annotations

import math
from typing import Any

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from loadshare.io_types import FloatArray


@intrinsic
def fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:  # pragma: no cover (compiled)
    """``a·b + c`` with one rounding (LLVM ``llvm.fma.f64``), for compiled code."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d, d]),
                                            "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def dot2(a0: float, b0: float, a1: float, b1: float, single: bool) -> float:  # pragma: no cover
    """``a0·b0 + a1·b1`` rounded as one entry of numpy's (N, 2) @ (2, 2); ``single``: N = 1."""
    if single:
        return a0 * b0 + a1 * b1
    return fma(a1, b1, a0 * b0)  # type: ignore[call-arg]  # (an intrinsic: no typing context here)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def points_in_frame(pts: FloatArray, ox: float, oy: float, r00: float, r01: float, r10: float,
                    r11: float, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[:] = (pts − (ox, oy)) @ [[r00, r01], [r10, r11]]``, numpy's rounding (module docstring).

    Args:
        pts: (N, 2) points [m].
        ox, oy: the origin subtracted first [m].
        r00, r01, r10, r11: the (2, 2) matrix, row by row.
        out: (N, 2) result, written in place (may not alias ``pts``).
    """
    n = pts.shape[0]
    single = n == 1
    for i in range(n):
        x = pts[i, 0] - ox
        y = pts[i, 1] - oy
        out[i, 0] = dot2(x, r00, y, r10, single)
        out[i, 1] = dot2(x, r01, y, r11, single)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def points_from_frame(pts: FloatArray, ox: float, oy: float, r00: float, r01: float, r10: float,
                      r11: float, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[:] = (ox, oy) + pts @ [[r00, r01], [r10, r11]]``, numpy's rounding (module docstring)."""
    n = pts.shape[0]
    single = n == 1
    for i in range(n):
        x = pts[i, 0]
        y = pts[i, 1]
        out[i, 0] = ox + dot2(x, r00, y, r10, single)
        out[i, 1] = oy + dot2(x, r01, y, r11, single)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _row_dot4(A: FloatArray, i: int, B: FloatArray, j: int) -> float:  # pragma: no cover
    """Entry (i, j) of ``A @ B`` for 4×4 arrays as numpy's BLAS rounds it: ``a₀b₀`` rounded, then
    ``a₁b₁``, ``a₂b₂``, ``a₃b₃`` fused in, in order."""
    acc = A[i, 0] * B[0, j]
    for k in range(1, 4):
        acc = fma(A[i, k], B[k, j], acc)  # type: ignore[call-arg]  # (an intrinsic)
    return acc


@numba.njit(cache=True, nogil=True, error_model="numpy")
def planar_pose_of_product(A: FloatArray, B: FloatArray
                           ) -> tuple[float, float, float]:  # pragma: no cover (compiled)
    """(x, y, yaw) of the 4×4 pose ``A @ B``, with the entries rounded as numpy's product rounds
    them (``tests/test_planar_transform_kernels.py``); yaw is ``atan2(T₁₀, T₀₀)``."""
    return (_row_dot4(A, 0, B, 3), _row_dot4(A, 1, B, 3),
            math.atan2(_row_dot4(A, 1, B, 0), _row_dot4(A, 0, B, 0)))
