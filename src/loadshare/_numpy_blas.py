"""numpy's own BLAS library, callable from compiled (numba) code.

numpy hands a dot product of two vectors to ``cblas_ddot`` and a vector-by-matrix product to
``cblas_dgemv`` of the BLAS it was built with. With a few dozen terms or more, the rounding of these
is the library's microkernel's (on this machine's numpy wheel OpenBLAS 0.3.31's Haswell kernels, with
fused multiply-adds over unrolled lanes): a compiled loop in any fixed order differs from it in the
last bit (18 orders were tried, session 14). Calling the very function numpy calls gives numpy's
result to the bit, and costs a C call instead of a numpy call.

The library is the one numpy loaded (found in ``/proc/self/maps``); the two functions' addresses
are given to numba's linker by name (``llvmlite.binding.add_symbol``), so kernels that call them
can be cached: the cached machine code names the symbol, resolved again when it is loaded.

Only the 64-bit-integer interface of numpy's Linux wheels (``scipy-openblas64``: symbols
``scipy_cblas_ddot64_`` and ``scipy_cblas_dgemv64_``) is bound. With another numpy (a distribution's
build against its own BLAS, another OS) :data:`AVAILABLE` is False and the callers keep their numpy
code; the results are the same, only slower. ``tests/test_numpy_blas.py`` checks the bound functions
against numpy on random vectors of many lengths, and that a numpy wheel has them.
"""

from __future__ import annotations

import ctypes
from typing import Any

import llvmlite.binding as llvm
import numpy as np  # noqa: F401  (numpy must be loaded: its BLAS is looked up among the loaded files)
from numba import types

DDOT_SYMBOL = "scipy_cblas_ddot64_"
DGEMV_SYMBOL = "scipy_cblas_dgemv64_"
CBLAS_COL_MAJOR = 102
CBLAS_NO_TRANS = 111


def _loaded_numpy_blas() -> tuple[str, int, int] | None:
    """The loaded shared library that exports numpy's wheel BLAS symbols: (path, address of
    ``cblas_ddot``, of ``cblas_dgemv``), or None."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            fields = [line.split(maxsplit=5) for line in maps]
    except OSError:
        return None
    paths = {f[5].strip() for f in fields if len(f) == 6}  # address perms offset dev inode path
    for path in sorted(p for p in paths if "openblas" in p.rsplit("/", 1)[-1].lower()):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        if hasattr(lib, DDOT_SYMBOL) and hasattr(lib, DGEMV_SYMBOL):
            address = ctypes.cast(getattr(lib, DDOT_SYMBOL), ctypes.c_void_p).value
            address2 = ctypes.cast(getattr(lib, DGEMV_SYMBOL), ctypes.c_void_p).value
            if address and address2:
                return path, address, address2
    return None


_FOUND = _loaded_numpy_blas()
LIBRARY_PATH: str | None = None if _FOUND is None else _FOUND[0]
AVAILABLE: bool = _FOUND is not None
if _FOUND is not None:
    # Only these two names go to numba's linker. Loading the library into the global symbol scope
    # instead (load_library_permanently) lets a second OpenBLAS loaded later (scipy's, which numba's
    # LAPACK calls use) bind its internal symbols to numpy's copy: its buffers then fail.
    llvm.add_symbol(DDOT_SYMBOL, _FOUND[1])
    llvm.add_symbol(DGEMV_SYMBOL, _FOUND[2])

# double cblas_ddot(blasint n, const double *x, blasint incx, const double *y, blasint incy)
cblas_ddot: Any = types.ExternalFunction(
    DDOT_SYMBOL,
    types.float64(types.int64, types.voidptr, types.int64, types.voidptr, types.int64),
)
# void cblas_dgemv(order, trans, blasint m, blasint n, double alpha, const double *a, blasint lda,
#                  const double *x, blasint incx, double beta, double *y, blasint incy)
cblas_dgemv: Any = types.ExternalFunction(
    DGEMV_SYMBOL,
    types.void(types.int32, types.int32, types.int64, types.int64, types.float64, types.voidptr,
               types.int64, types.voidptr, types.int64, types.float64, types.voidptr, types.int64),
)
