"""daqp's C solver, callable from compiled (numba) code.

``daqp.solve`` (the Python binding, Cython) fills three C structs and calls ``daqp_quadprog``. In
the controller's cycle that call costs about 17 µs of which the solve proper (three iterations on
43 rows) is a few: the rest is the binding's argument handling and the return values' boxing, with
the caches cold. A compiled kernel can fill the same structs and call the same function, in the
same compiled call as the rows before it and the verification after it
(:func:`~loadshare.safety._filter_step_kernels.filter_step`): the same C code on the same inputs,
so the same floats to the bit.

The function's address is given to numba's linker under a name of our own
(``llvmlite.binding.add_symbol``, as :mod:`loadshare._numpy_blas` does for numpy's BLAS), so
kernels that call it can be cached.

The structs' layout is daqp's (``csrc/include/types.h`` and ``api.h`` of the release): it is bound
only for the releases whose headers were read (:data:`VERIFIED_VERSIONS`). With another release
:data:`AVAILABLE` is False and the filter keeps calling ``daqp.solve``; the results are the same,
only slower. The settings are the ones ``daqp.solve`` passes by default, filled by daqp's own
``daqp_default_settings`` (in 0.11.0 the same constants). ``tests/test_daqp_binding.py`` checks the
compiled call against ``daqp.solve`` to the bit (solution, multipliers, exit flag, iterations) on
random problems, feasible and not.

x86-64 layout (0.11.0), 8-byte words:

- ``DAQPProblem`` (80 bytes): ``int n, m, ms`` (and padding), then the pointers ``H, f, A,
  bupper, blower, sense, break_points``, then ``int nh, problem_type``;
- ``DAQPResult`` (64 bytes): the pointers ``x, lam``, ``double fval, soft_slack``, ``int exitflag,
  iter, nodes`` (and padding), ``double solve_time, setup_time``;
- ``DAQPSettings``: 136 bytes, written by ``daqp_default_settings`` into :data:`SETTINGS`.
"""

from __future__ import annotations

import ctypes
import importlib.metadata
import sys
from typing import Any

import daqp
import llvmlite.binding as llvm
import numpy as np
from numba import types

# the releases whose headers this layout was read from
VERIFIED_VERSIONS = frozenset({"0.11.0"})
QUADPROG_SYMBOL = "loadshare_daqp_quadprog"  # our own name for daqp's daqp_quadprog
PROBLEM_WORDS = 10  # sizeof(DAQPProblem) / 8
RESULT_WORDS = 8  # sizeof(DAQPResult) / 8
RESULT_EXIT_WORD = 4  # int exitflag (low half), int iter (high half)
SETTINGS_WORDS = 17  # sizeof(DAQPSettings) / 8


def _bind() -> tuple[int, np.ndarray] | None:
    """(the address of ``daqp_quadprog``, the default settings' bytes) for a verified daqp
    release on x86-64 Linux, else None."""
    try:
        version = importlib.metadata.version("daqp")
    except importlib.metadata.PackageNotFoundError:
        return None
    if version not in VERIFIED_VERSIONS or sys.platform != "linux" or sys.maxsize != 2**63 - 1:
        return None
    path = getattr(daqp, "__file__", None)
    if not path:
        return None
    try:
        lib = ctypes.CDLL(path)  # the extension module ``import daqp`` loaded
        quadprog = lib.daqp_quadprog
        default_settings = lib.daqp_default_settings
    except (OSError, AttributeError):
        return None
    address = ctypes.cast(quadprog, ctypes.c_void_p).value
    if not address:
        return None
    settings = np.zeros(SETTINGS_WORDS, dtype=np.int64)
    default_settings.restype = None
    default_settings(ctypes.c_void_p(settings.ctypes.data))
    return address, settings


_FOUND = _bind()
AVAILABLE: bool = _FOUND is not None
# daqp_default_settings' bytes (zeros where the binding is not available: then never passed)
SETTINGS: np.ndarray = np.zeros(SETTINGS_WORDS, dtype=np.int64) if _FOUND is None else _FOUND[1]
SETTINGS.setflags(write=False)
if _FOUND is not None:
    llvm.add_symbol(QUADPROG_SYMBOL, _FOUND[0])

# void daqp_quadprog(DAQPResult *res, DAQPProblem *qp, DAQPSettings *settings)
daqp_quadprog: Any = types.ExternalFunction(
    QUADPROG_SYMBOL, types.void(types.voidptr, types.voidptr, types.voidptr)
)

