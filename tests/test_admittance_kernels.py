"""The compiled admittance step equals the numpy implementation it replaced.

``ReferenceTwoMassAdmittance`` (tests/reference/admittance_reference.py) is
:class:`loadshare.admittance.TwoMassAdmittance` before the per-step cost was cut (``Φ @ s + Γ @ u``
with numpy), copied unchanged apart from its name and without the analysis methods it does not
need. Both get the same seeded random sequences of
inputs — zero, typical and huge finite wrenches, obstacle forces, restarts from a given error or
not, measured dt jittered around the period, at and beyond the clamp (0, negative, overruns) — for
the thesis gains and for gains with integrators (K = 0, D_base = 0) and coupling. The discrete
system (Φ, Γ), the quantised dt and the flags agree exactly; the kernel sums the same products as
numpy's matrix-vector products, whose BLAS kernel may add them in another order, so the state
agrees to 1e-12 of its size.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

from loadshare._admittance_kernels import propagate
from loadshare.admittance import TwoMassAdmittance
from loadshare.errors import InputError
from loadshare.params import AdmittanceParams
from reference.admittance_reference import ReferenceTwoMassAdmittance

FloatArray = NDArray[np.float64]
TOL = 1e-12


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
PARAMS = {
    "thesis": AdmittanceParams(),
    "integrators": AdmittanceParams(  # K = 0 on x and rx, D_base = 0 on y
        stiffness=(0.0, 150.0, 500.0, 0.0, 500.0, 100.0),
        damping_base=(20.0, 0.0, 0.0, 0.0, 0.0, 4.0),
    ),
    "coupled_heavy": AdmittanceParams(
        mass_ee=(3.0, 2.0, 1.5, 0.5, 0.7, 0.9),
        damping_coupling=(5.0, 2.0, 1.0, 0.5, 0.3, 1.5),
        mass_base=(80.0, 60.0, 10.0, 10.0, 10.0, 20.0),
        damping_base=(200.0, 150.0, 0.0, 0.0, 0.0, 40.0),
    ),
}


def _close(new: FloatArray, ref: FloatArray, scale: float) -> bool:
    """Equal within 1e-12 relative, or 1e-12 of ``scale`` (the state's size) near zero."""
    return new.shape == ref.shape and bool(
        np.all(np.abs(new - ref) <= TOL * np.maximum(np.abs(ref), scale))
    )


def _inputs(rng: np.random.Generator) -> tuple[FloatArray, FloatArray, float, FloatArray | None]:
    """Random inputs, and now and then a new error to restart from (``reset``; issue 15 removed
    the step's measured-error argument that this used to exercise)."""
    size = rng.choice([0.0, 1e-6, 1.0, 20.0, 1e6])
    f_ext = rng.normal(size=6) * size
    f_obs = rng.normal(size=3) * rng.choice([0.0, 5.0, 1e4])
    dt = float(
        rng.choice([0.01 + rng.normal() * 2e-4, 0.01, 0.0, -0.01, 1e-4, 5e-5, 0.05, 0.0500004, 1.0])
    )
    x_meas = rng.normal(size=6) * 0.05 if rng.uniform() < 0.2 else None
    return f_ext, f_obs, dt, x_meas


# --------------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(PARAMS))
def test_step_equals_the_reference_over_random_inputs_and_measured_dt(name: str) -> None:
    params = PARAMS[name]
    rng = np.random.default_rng(sorted(PARAMS).index(name) + 100)
    new, ref = TwoMassAdmittance(params, cache_size=16), ReferenceTwoMassAdmittance(params, 16)
    x0 = rng.normal(size=6) * 0.02
    new.reset(x0)
    ref.reset(x0)
    clamped = 0
    for k in range(1200):
        f_ext, f_obs, dt, x_meas = _inputs(rng)
        if x_meas is not None:
            new.reset(x_meas)
            ref.reset(x_meas)
        got, expected = new.step(f_ext, f_obs, dt), ref.step(f_ext, f_obs, dt)
        assert (got.dt_s, got.dt_clamped, got.expm_computed) == (
            expected.dt_s,
            expected.dt_clamped,
            expected.expm_computed,
        )
        scale = float(np.abs(ref._s).max())
        for field in ("twist_base_des", "twist_ee_rel_des", "x_error"):
            a, b = getattr(got, field), getattr(expected, field)
            assert _close(a, b, scale), (k, field, a.tolist(), b.tolist())
        clamped += got.dt_clamped
        if k % 400 == 399:  # back to rest now and then, so huge inputs do not mask the rest
            new.reset()
            ref.reset()
    assert 200 < clamped < 1000
    assert new.discretisation_count == ref._discretisations


def test_the_kernel_equals_numpy_matrix_vector_products_on_dense_random_systems() -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        n, k = int(rng.integers(1, 20)), int(rng.integers(0, 5))
        phi = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3)
        gamma = rng.normal(size=(n, 6 + k))
        s, f_ext, f_obs = rng.normal(size=n), rng.normal(size=6), rng.normal(size=k)
        expected = phi @ s + gamma @ np.concatenate([f_ext, f_obs])
        terms = np.abs(phi) @ np.abs(s) + np.abs(gamma) @ np.abs(np.concatenate([f_ext, f_obs]))
        got = propagate(phi, gamma, s, f_ext, f_obs)
        assert np.all(np.abs(got - expected) <= TOL * terms)


def test_results_and_state_are_independent_copies() -> None:
    adm = TwoMassAdmittance(AdmittanceParams())
    r1 = adm.step(np.full(6, 10.0), np.ones(3), 0.01)
    before = adm.state
    r1.x_error[:] = 99.0
    r1.twist_base_des[:] = 99.0
    r1.twist_ee_rel_des[:] = 99.0
    after = adm.state
    for a, b in ((before.x_error, after.x_error), (before.twist_base, after.twist_base)):
        np.testing.assert_array_equal(a, b)
    r2 = adm.step(np.zeros(6), np.zeros(3), 0.01)
    assert not np.shares_memory(r2.x_error, adm._s)
    assert r1.x_error[0] == 99.0  # the earlier result is not touched by the next step


def _outcome(call: Callable[[], object]) -> object:
    try:
        call()
    except (InputError, TypeError, ValueError) as exc:
        return type(exc), str(exc)
    return None


@pytest.mark.parametrize(
    "args",
    [
        (np.zeros(5), np.zeros(3), 0.01),
        ([0.0, 0.0, math.nan, 0.0, 0.0, 0.0], np.zeros(3), 0.01),
        (np.zeros(6), [0.0, math.inf, 0.0], 0.01),
        (np.zeros(6), np.zeros(6), 0.01),
        (np.zeros(6), np.zeros(3), math.nan),
        (np.zeros(6), np.zeros(3), "soon"),
        (np.zeros(6), np.zeros(3), None),
        ("wrench", np.zeros(3), 0.01),
    ],
)
def test_bad_inputs_fail_with_the_reference_error_and_leave_the_same_state(args: tuple) -> None:
    new, ref = TwoMassAdmittance(AdmittanceParams()), ReferenceTwoMassAdmittance(AdmittanceParams())
    for adm in (new, ref):
        adm.step(np.full(6, 3.0), np.ones(3), 0.01)
    expected = _outcome(lambda: ref.step(*args))
    assert expected is not None
    assert _outcome(lambda: new.step(*args)) == expected
    assert _close(new.state.x_error, ref.state.x_error, 1e-3)
    assert _close(new.state.twist_base, ref.state.twist_base, 1e-3)
