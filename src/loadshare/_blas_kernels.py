"""Compiled (numba) small products that round exactly as numpy's BLAS rounds them.

The controller's glue moves point sets between frames with ``(P − o) @ R`` and ``o + P @ R`` (an
(N, 2) array by a (2, 2) one), composes 4×4 poses and tests obstacle rows with ``A @ u`` (an (m, 3)
array by a (3,) vector). numpy hands these products to its BLAS, whose kernels accumulate with fused
multiply-adds (one rounding for ``a·b + c``). Measured on this machine's numpy (OpenBLAS):

- (N, 2) @ (2, 2): every entry is ``fma(p₁, r₁ⱼ, p₀ r₀ⱼ)`` for N ≥ 2; for N = 1 numpy takes another
  path, the plain ``p₀ r₀ⱼ + p₁ r₁ⱼ`` with both products rounded;
- 4×4 @ 4×4: ``a₀b₀`` rounded, then ``a₁b₁``, ``a₂b₂``, ``a₃b₃`` fused in, in order; 3×3 @ 3×3
  the same with three terms, also when the right factor is a transposed 3×3 block of a 4×4 pose
  (``R @ T[:3, :3].T``);
- (m, 3) @ (3,): ``fma(a₂, x₂, fma(a₀, x₀, a₁ x₁))`` for m ≥ 2, the plain sum in order for m = 1
  (and (N, 2) @ (2,), which :mod:`loadshare.obstacles._direction_kernels` uses: ``fma(a₀, x₀,
  a₁ x₁)`` for N ≥ 2).

A compiled loop that writes the products plainly therefore differs from numpy in the last bit on
about half of the entries, and so did every earlier attempt to compile this glue (numba's
``fastmath={"contract"}`` fuses the other product). Here the fused step is asked for explicitly
(:func:`fma`, LLVM's ``llvm.fma.f64``, correctly rounded on any CPU), so these loops give numpy's
result to the bit; ``tests/test_blas_kernels.py`` checks each on random inputs of many sizes, and
the controller's recordings are compared to the bit before and after. On a machine whose numpy
rounds otherwise those tests fail and say so; the controller's results would then differ from
numpy's in the last bit only.

Longer products are not rewritten: with a few dozen terms the rounding is the BLAS microkernel's
(unrolled lanes), so :func:`vector_dot` and :func:`vector_by_matrix` call the very library function
numpy calls (:mod:`loadshare._numpy_blas`), where that library is bound. :func:`pairwise_sum` is
numpy's own summation of a contiguous vector (``np.sum``), which is not BLAS but sets the rounding
of every ``a.sum()`` the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from loadshare._numpy_blas import CBLAS_COL_MAJOR, CBLAS_NO_TRANS, cblas_ddot, cblas_dgemv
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


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def dot2_row(a0: float, x0: float, a1: float, x1: float, single: bool) -> float:  # pragma: no cover
    """One entry of numpy's (N, 2) @ (2,) (a matrix by a vector): ``fma(a0, x0, a1·x1)`` for
    N ≥ 2, the plain sum for N = 1 (module docstring): :func:`dot2` with the terms swapped (the
    product by a (2, 2) matrix fuses the other term; a sum of two is the same in either order)."""
    return dot2(a1, x1, a0, x0, single)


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
def product3(A: FloatArray, B: FloatArray, transpose_b: bool) -> FloatArray:  # pragma: no cover
    """``A @ B`` (``transpose_b``: ``A @ B[:3, :3].T``) of 3×3 blocks as numpy's BLAS rounds it:
    ``a₀b₀`` rounded, then ``a₁b₁`` and ``a₂b₂`` fused in, in order."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            if transpose_b:
                acc = A[i, 0] * B[j, 0]
                acc = fma(A[i, 1], B[j, 1], acc)  # type: ignore[call-arg]  # (an intrinsic)
                C[i, j] = fma(A[i, 2], B[j, 2], acc)
            else:
                acc = A[i, 0] * B[0, j]
                acc = fma(A[i, 1], B[1, j], acc)  # type: ignore[call-arg]
                C[i, j] = fma(A[i, 2], B[2, j], acc)
    return C


@numba.njit(cache=True, nogil=True, error_model="numpy")
def planar_pose_of_product(A: FloatArray, B: FloatArray
                           ) -> tuple[float, float, float]:  # pragma: no cover (compiled)
    """(x, y, yaw) of the 4×4 pose ``A @ B``, with the entries rounded as numpy's product rounds
    them (``tests/test_blas_kernels.py``); yaw is ``atan2(T₁₀, T₀₀)``."""
    return (_row_dot4(A, 0, B, 3), _row_dot4(A, 1, B, 3),
            math.atan2(_row_dot4(A, 1, B, 0), _row_dot4(A, 0, B, 0)))


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def row_dot3(a0: float, x0: float, a1: float, x1: float, a2: float, x2: float,
              single: bool) -> float:  # pragma: no cover (compiled)
    """One entry of numpy's (m, 3) @ (3,); ``single``: m = 1 (module docstring)."""
    if single:
        return a0 * x0 + a1 * x1 + a2 * x2
    return fma(a2, x2, fma(a0, x0, a1 * x1))  # type: ignore[call-arg]  # (an intrinsic)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def max_row_excess(A: FloatArray, b: FloatArray, x: FloatArray) -> float:  # pragma: no cover
    """``np.max(A @ x − b)`` for an (m, 3) ``A`` (m ≥ 1), with numpy's rounding of the product
    (module docstring) and its NaN rule (any NaN: NaN)."""
    m = A.shape[0]
    out = -math.inf
    x0, x1, x2 = x[0], x[1], x[2]
    single = m == 1
    for i in range(m):
        v = row_dot3(A[i, 0], x0, A[i, 1], x1, A[i, 2], x2, single) - b[i]
        if math.isnan(v):
            return math.nan
        if v > out:
            out = v
    return out


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _pairwise_block(a: FloatArray, lo: int, n: int) -> float:  # pragma: no cover (compiled)
    """``a[lo:lo + n].sum()`` for n ≤ 128, as numpy sums it: in order below 8 terms, otherwise
    eight partial sums over the blocks of eight, combined pairwise, then the remainder in order."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    end8 = lo + n - (n % 8)
    while i < end8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        res += a[i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _pairwise_range(a: FloatArray, lo: int, n: int) -> float:  # pragma: no cover (compiled)
    """``a[lo:lo + n].sum()`` as numpy sums it (``pairwise_sum`` in its ``loops_utils.h``): above
    128 terms the sum of the two halves (the first rounded down to a multiple of 8), each summed so.

    numpy's recursion, run on an explicit stack (a recursive kernel loaded from numba's cache
    crashes): frame state 0 sums the left half next, 1 the right half, 2 adds the two.
    """
    f_lo = np.empty(64, dtype=np.int64)
    f_n = np.empty(64, dtype=np.int64)
    f_state = np.empty(64, dtype=np.int64)
    f_left = np.empty(64)
    depth = 0
    f_lo[0], f_n[0], f_state[0] = lo, n, 0
    ret = 0.0
    while depth >= 0:
        cl, cn, st = f_lo[depth], f_n[depth], f_state[depth]
        if cn <= 128:
            ret = _pairwise_block(a, cl, cn)
            depth -= 1
            continue
        n2 = cn // 2
        n2 -= n2 % 8
        if st == 0:
            f_state[depth] = 1
            depth += 1
            f_lo[depth], f_n[depth], f_state[depth] = cl, n2, 0
        elif st == 1:
            f_left[depth] = ret
            f_state[depth] = 2
            depth += 1
            f_lo[depth], f_n[depth], f_state[depth] = cl + n2, cn - n2, 0
        else:
            ret = f_left[depth] + ret
            depth -= 1
    return ret


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def pairwise_sum(a: FloatArray, n: int) -> float:  # pragma: no cover (compiled)
    """``a[:n].sum()`` of a contiguous float64 vector (or row), to the bit as numpy sums it."""
    if n <= 128:
        return _pairwise_block(a, 0, n)
    return _pairwise_range(a, 0, n)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def vector_dot(x: FloatArray, y: FloatArray) -> float:  # pragma: no cover (compiled)
    """``x @ y`` of two contiguous float64 vectors of one length, by the ``cblas_ddot`` numpy calls
    (:mod:`loadshare._numpy_blas`; only where :data:`loadshare._numpy_blas.AVAILABLE`)."""
    return cblas_ddot(x.shape[0], x.ctypes, 1, y.ctypes, 1)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def vector_by_matrix(x: FloatArray, A: FloatArray) -> FloatArray:  # pragma: no cover (compiled)
    """``x @ A`` of a contiguous (k,) vector and a C-contiguous (k, c) matrix with c ≥ 2, by the
    ``cblas_dgemv`` numpy calls (column-major (c, k), not transposed; only where
    :data:`loadshare._numpy_blas.AVAILABLE`). With one column numpy takes its dot product instead
    (:func:`vector_dot`)."""
    k, c = A.shape
    out = np.zeros(c)
    cblas_dgemv(CBLAS_COL_MAJOR, CBLAS_NO_TRANS, c, k, 1.0, A.ctypes, c, x.ctypes, 1, 0.0,
                out.ctypes, 1)
    return out
