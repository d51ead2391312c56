"""Exact Euclidean projection onto a polyhedron, by the daqp dual active-set QP solver.

Solves ``min ½‖z − z₀‖²  s.t.  A z ≤ b`` for a few variables (the safety filter has 3, 4 with a
slack) and up to a few thousand constraints. daqp (Arnström, Bemporad & Axehill 2022, a dual
active-set method for dense QPs, C with Python bindings, on PyPI) replaced the hand-written
Goldfarb–Idnani solver of issue 5 (now ``tests/reference/qp_dual_active_set.py``) after a side by
side measurement (issue 12, 3000 random filter-shaped problems, 3 variables, 39–335 rows, on this
2-core machine under load): the same solutions to 4e-14 and the same feasibility verdict in every
problem, median 34 µs against 169 µs. A weighted problem ``min ‖W(u − u₀)‖²`` becomes this one with
``z = W u``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import daqp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.io_types import FloatArray
from loadshare.safety import _daqp_binding
from loadshare.safety._qp_kernels import daqp_inputs, projection_by_daqp


@dataclass(frozen=True)
class ProjectionResult:
    """Outcome of :func:`project_onto_polyhedron`.

    Attributes:
        z: (n,) the projection (the last iterate when infeasible).
        feasible: False when the constraints have no common point.
        active: indices of the constraints active at the solution.
        multipliers: (len(active),) their Lagrange multipliers (≥ 0).
        iterations: constraints added or dropped.
    """

    z: FloatArray
    feasible: bool
    active: tuple[int, ...]
    multipliers: FloatArray
    iterations: int


@lru_cache(maxsize=32)
def _fixed_inputs(n: int, m: int) -> tuple[FloatArray, FloatArray, NDArray[np.int32]]:
    """The identity Hessian, the lower bounds (−1e30: none) and the constraint senses (daqp reads
    them and leaves them unchanged, so one set per size serves every call)."""
    return np.eye(n), np.full(m, -1e30), np.zeros(m, dtype=np.int32)


def project_onto_polyhedron(z0: ArrayLike, A: ArrayLike, b: ArrayLike) -> ProjectionResult:
    """Euclidean projection of ``z0`` onto ``{z : A z ≤ b}``.

    Args:
        z0: (n,) point to project.
        A: (m, n) constraint normals (rows need not be normalised; zero rows are skipped).
        b: (m,) right-hand sides.

    Returns:
        The :class:`ProjectionResult` (``active``: the constraints with a positive multiplier).
    """
    z = np.array(z0, dtype=np.float64, copy=True).reshape(-1)
    A_arr = np.ascontiguousarray(np.asarray(A, dtype=np.float64).reshape(-1, z.size))
    b_arr = np.ascontiguousarray(np.asarray(b, dtype=np.float64).reshape(-1))
    f, upper, infeasible = daqp_inputs(z, A_arr, b_arr)  # zero rows skipped, bounds capped at 1e30
    if infeasible:
        return ProjectionResult(z, False, (), np.zeros(0), 0)  # 0·z ≤ b < 0 has no solution
    feasible, x, lam, iterations = solve_prepared(f, A_arr, upper)
    if not feasible:
        return ProjectionResult(z, False, (), np.zeros(0), iterations)
    active = np.flatnonzero(lam > 0.0)
    return ProjectionResult(x, True, tuple(int(i) for i in active), lam[active], iterations)


def solve_prepared(f: FloatArray, A: FloatArray, upper: FloatArray
                   ) -> tuple[bool, FloatArray, FloatArray, int]:
    """daqp on the inputs :func:`project_onto_polyhedron` prepares (``daqp_inputs``): the
    projection of ``−f`` onto ``{z : A z ≤ upper}`` without the checks and conversions.

    Where daqp's C solver is bound (:data:`loadshare.safety._daqp_binding.AVAILABLE`) one compiled
    call makes the call ``daqp.solve`` makes (:func:`~._qp_kernels.projection_by_daqp`), else
    ``daqp.solve`` itself: the same floats either way.

    Args:
        f: (n,) ``−z₀``, contiguous float64.
        A: (m, n) C-contiguous float64 rows (no zero row).
        upper: (m,) bounds, contiguous float64, capped at 1e30.

    Returns:
        (feasible, z (the solution; meaningless when infeasible), the (m,) Lagrange multipliers,
        iterations).
    """
    if (_daqp_binding.AVAILABLE and A.flags.c_contiguous and f.flags.c_contiguous
            and upper.flags.c_contiguous):  # (the structs point into the arrays' memory)
        return projection_by_daqp(f, A, upper, _daqp_binding.SETTINGS)
    return solve_by_binding(f, A, upper)


def solve_by_binding(f: FloatArray, A: FloatArray, upper: FloatArray
                     ) -> tuple[bool, FloatArray, FloatArray, int]:
    """:func:`solve_prepared` by daqp's Python binding (``daqp.solve``)."""
    H, lower, sense = _fixed_inputs(f.size, upper.size)
    x, _, flag, info = daqp.solve(H, f, A, upper, lower, sense)
    if flag < 1:
        return False, f, np.zeros(0), int(info.get("iterations", 0))
    return (True, np.asarray(x, dtype=np.float64), np.asarray(info["lam"], dtype=np.float64),
            int(info["iterations"]))
