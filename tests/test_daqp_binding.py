"""daqp's C solver called from compiled code (loadshare.safety._daqp_binding).

The compiled call fills daqp's structs as ``daqp.solve`` does and calls the same C function, so it
must give ``daqp.solve``'s result to the bit: the solution, every multiplier, the exit flag and the
number of iterations, on feasible and infeasible problems of many sizes. A wrong struct layout would
hand the solver other sizes, bounds or tolerances: the results (or the iteration counts) would
differ.
"""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest

from loadshare.safety import _daqp_binding
from loadshare.safety._qp_kernels import projection_by_daqp
from loadshare.safety.qp import project_onto_polyhedron, solve_by_binding, solve_prepared

needs_binding = pytest.mark.skipif(not _daqp_binding.AVAILABLE, reason="daqp is not bound here")


def test_a_verified_daqp_release_is_bound() -> None:
    """A release whose headers were read must be bound: otherwise the filter falls back to
    ``daqp.solve`` unnoticed. (Another release skips here, and the filter is only slower.)"""
    if importlib.metadata.version("daqp") not in _daqp_binding.VERIFIED_VERSIONS:
        pytest.skip("another daqp release: the binding stays off")
    assert _daqp_binding.AVAILABLE


@needs_binding
def test_the_settings_are_daqps_defaults_read_through_the_layout() -> None:
    """``daqp_default_settings`` wrote them; read back through the header's layout they are the
    defaults ``daqp.solve`` passes (its keyword defaults, daqp 0.11.0)."""
    words = np.asarray(_daqp_binding.SETTINGS)
    doubles = words.view(np.float64)
    # primal, dual, zero, pivot, progress tolerances; fval_bound; eps_prox, eta_prox, rho_soft
    np.testing.assert_array_equal(doubles[:5], [1e-6, 1e-12, 1e-11, 1e-8, 1e-14])
    assert (int(words[5]) & 0xFFFFFFFF, int(words[5]) >> 32) == (10, 10000)  # cycle_tol, iter_limit
    np.testing.assert_array_equal(doubles[6:9], [1e30, -1e-6, -1.0])
    np.testing.assert_array_equal(doubles[12:14], [3.7e-11, 1e-9])  # sing_tol, refactor_tol
    assert (int(words[16]) & 0xFFFFFFFF, int(words[16]) >> 32) == (0, 1)  # eq_reduction, presolve


def _problem(rng: np.random.Generator, feasible: bool
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, A, b) with n = 2–4 and 1–400 rows over three decades; feasible: met with slack by a
    random point, else with one pair of rows that contradict each other."""
    n = int(rng.choice([2, 3, 4]))
    m = int(rng.integers(1, 400))
    A = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-2, 1, (m, 1))
    b = A @ rng.normal(size=n) + rng.exponential(size=m)
    if not feasible:
        i = int(rng.integers(m))
        A = np.vstack([A, -A[i]])
        b = np.append(b, -b[i] - rng.exponential() - 1e-3)
    f = rng.normal(size=n) * 10.0 ** rng.uniform(-1, 1)
    return f, np.ascontiguousarray(A), b


@needs_binding
@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_call_equals_daqp_solve_to_the_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    verdicts = {True: 0, False: 0}
    iterations = set()
    for _ in range(700):
        f, A, b = _problem(rng, bool(rng.uniform() < 0.8))
        ours = projection_by_daqp(f, A, b, _daqp_binding.SETTINGS)
        theirs = solve_by_binding(f, A, b)
        assert ours[0] == theirs[0]
        assert ours[3] == theirs[3]
        np.testing.assert_array_equal(ours[1], theirs[1])
        np.testing.assert_array_equal(ours[2], theirs[2])
        verdicts[bool(theirs[0])] += 1
        iterations.add(theirs[3])
    # both verdicts and many active-set paths were compared, not only easy problems
    assert verdicts[True] >= 400 and verdicts[False] >= 80
    assert len(iterations) >= 10


@needs_binding
def test_the_compiled_projection_is_a_projection() -> None:
    """The KKT conditions of ``min ½‖z − z₀‖²  s.t.  A z ≤ b`` at the compiled call's solution:
    z − z₀ + Aᵀλ = 0, λ ≥ 0, A z ≤ b, λ (b − A z) = 0."""
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(300):
        f, A, b = _problem(rng, True)
        feasible, z, lam, _ = solve_prepared(f, A, b)
        if not feasible:
            continue
        checked += 1
        scale = 1.0 + np.abs(f).max() + np.abs(b).max()
        np.testing.assert_allclose(z + f + A.T @ lam, 0.0, atol=1e-9 * scale)
        assert np.all(lam >= 0.0)
        assert np.all(A @ z <= b + 1e-6 * scale)
        np.testing.assert_allclose(lam * (b - A @ z), 0.0, atol=1e-8 * scale)
    assert checked >= 200


def test_the_projection_is_the_same_with_and_without_the_binding(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``project_onto_polyhedron`` takes the compiled call where bound, ``daqp.solve`` else."""
    rng = np.random.default_rng(11)
    problems = [_problem(rng, k % 4 != 0) for k in range(100)]
    bound = [project_onto_polyhedron(-f, A, b) for f, A, b in problems]
    monkeypatch.setattr(_daqp_binding, "AVAILABLE", False)
    for (f, A, b), ours in zip(problems, bound, strict=True):
        theirs = project_onto_polyhedron(-f, A, b)
        assert (ours.feasible, ours.active, ours.iterations) == (
            theirs.feasible, theirs.active, theirs.iterations)
        np.testing.assert_array_equal(ours.z, theirs.z)
        np.testing.assert_array_equal(ours.multipliers, theirs.multipliers)


@needs_binding
def test_arrays_that_are_not_contiguous_take_daqp_solve_with_the_same_result() -> None:
    """The structs point into the arrays' memory: a strided view must not reach the compiled call
    (it would read other numbers); ``solve_prepared`` hands it to ``daqp.solve``."""
    rng = np.random.default_rng(13)
    for _ in range(50):
        f, A, b = _problem(rng, True)
        wide = np.zeros((A.shape[0], 2 * A.shape[1]))
        wide[:, ::2] = A
        strided = wide[:, ::2]
        assert not strided.flags.c_contiguous
        ours, theirs = solve_prepared(f, strided, b), solve_by_binding(f, A, b)
        assert ours[0] == theirs[0] and ours[3] == theirs[3]
        np.testing.assert_array_equal(ours[1], theirs[1])
        np.testing.assert_array_equal(ours[2], theirs[2])
