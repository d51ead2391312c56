"""The plain-float F/T pipeline equals the numpy implementation it replaced.

``ReferenceWrenchPipeline`` and ``reference_continuous_deadband`` below are :mod:`loadshare.wrench`
before the per-step cost was cut (numpy arrays throughout), copied unchanged apart from their names.
Both get the same seeded random sequences of readings — inside and beyond the deadband, saturated on
one axis, NaN and Inf entries, exactly zero — at random wrist orientations (rotations, rotations off
by rounding, arbitrary matrices), lever arms and measured dt (0, negative, jittered, long), for
several parameter sets. The elementwise stages (tare, gravity, compensation, fault flags) agree bit
for bit; the rotation to the control frame sums the same products as numpy's ``R @ v``, whose BLAS
kernel may add them in another order, so the stages after it agree to 1e-12 of the wrench's scale.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from loadshare.arrays import all_finite
from loadshare.errors import InputError
from loadshare.params import WrenchParams
from loadshare.wrench import WrenchPipeline, WrenchResult, continuous_deadband

FloatArray = NDArray[np.float64]
TOL = 1e-12


# --------------------------------------------------------------------------------------------------
# reference: the implementation before the plain-float rewrite (unchanged but for the names)
# --------------------------------------------------------------------------------------------------
def reference_continuous_deadband(v: FloatArray, width: float) -> FloatArray:
    n = math.sqrt(float(v @ v))
    if n <= width:
        return np.zeros_like(v)
    return v * ((n - width) / n)


def _reference_as_shape(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape != shape:
        raise InputError(f"{name}: shape {out.shape} is not the required {shape}")
    return out


def _reference_cross(a: FloatArray, b: FloatArray) -> FloatArray:
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


class ReferenceWrenchPipeline:
    def __init__(self, params: WrenchParams) -> None:
        self._params = params
        self._com_ft = np.asarray(params.payload_com_m, dtype=np.float64)
        self._weight_n = params.payload_mass_kg * params.gravity_mps2
        self._limits = np.array([params.saturation_force_n] * 3 + [params.saturation_torque_nm] * 3)
        self._limits *= params.saturation_fraction
        self._bias_ft = np.zeros(6)
        self._filtered = np.zeros(6)

    @property
    def bias_ft(self) -> FloatArray:
        return self._bias_ft.copy()

    def gravity_wrench_ft(self, R_base_ft: ArrayLike) -> FloatArray:
        R = _reference_as_shape("R_base_ft", R_base_ft, (3, 3))
        f = -self._weight_n * R[2, :]
        return np.concatenate([f, _reference_cross(self._com_ft, f)])

    def tare(self, wrench_ft: ArrayLike, R_base_ft: ArrayLike) -> None:
        w = _reference_as_shape("wrench_ft", wrench_ft, (6,))
        if not all_finite(w):
            raise InputError(f"wrench_ft = {w.tolist()}: tare needs a finite reading")
        if np.any(np.abs(w) > self._limits):
            raise InputError(
                f"wrench_ft = {w.tolist()}: tare needs a reading within "
                f"±{self._limits.tolist()} (not saturated)"
            )
        self._bias_ft = w - self.gravity_wrench_ft(R_base_ft)

    def reset(self) -> None:
        self._filtered = np.zeros(6)

    def process(
        self, wrench_ft: ArrayLike, R_base_ft: ArrayLike, p_ft_grasp_base: ArrayLike, dt_s: float
    ) -> WrenchResult:
        w = _reference_as_shape("wrench_ft", wrench_ft, (6,))
        R = _reference_as_shape("R_base_ft", R_base_ft, (3, 3))
        r = _reference_as_shape("p_ft_grasp_base", p_ft_grasp_base, (3,))
        if not (all_finite(R) and all_finite(r) and math.isfinite(dt_s)):
            raise InputError(
                f"R_base_ft, p_ft_grasp_base, dt_s = {R.tolist()}, {r.tolist()}, {dt_s}: "
                "must be finite"
            )
        compensated = w - self._bias_ft - self.gravity_wrench_ft(R)
        non_finite = not all_finite(w)
        saturated = (not non_finite) and bool(np.any(np.abs(w) > self._limits))
        if non_finite or saturated:
            return WrenchResult(np.zeros(6), saturated, non_finite, compensated, np.zeros(6))

        f_c = R @ compensated[:3]
        m_c = R @ compensated[3:] + _reference_cross(r, f_c)
        p = self._params
        unfiltered = np.concatenate(
            [
                reference_continuous_deadband(f_c, p.deadband_force_n),
                reference_continuous_deadband(m_c, p.deadband_torque_nm),
            ]
        )
        if p.lowpass_cutoff_hz > 0.0:
            alpha = -math.expm1(-2.0 * math.pi * p.lowpass_cutoff_hz * max(dt_s, 0.0))
            self._filtered = self._filtered + alpha * (unfiltered - self._filtered)
            out = self._filtered.copy()
        else:
            out = unfiltered.copy()
        return WrenchResult(out, False, False, compensated, unfiltered)


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
PARAMS = {
    "thesis": WrenchParams(),
    "no_filter": WrenchParams(lowpass_cutoff_hz=0.0),
    "no_payload": WrenchParams(payload_mass_kg=0.0),
    "no_deadband": WrenchParams(deadband_force_n=0.0, deadband_torque_nm=0.0),
    "wide_band_fast_filter": WrenchParams(
        deadband_force_n=20.0, deadband_torque_nm=3.0, lowpass_cutoff_hz=200.0,
        payload_com_m=(0.03, -0.02, 0.12), saturation_fraction=0.5,
    ),
}  # fmt: skip


def _same_bits(new: FloatArray, ref: FloatArray) -> bool:
    return new.dtype == ref.dtype and new.shape == ref.shape and new.tobytes() == ref.tobytes()


def _close(new: FloatArray, ref: FloatArray, scale: float) -> bool:
    """Equal within 1e-12 relative, or 1e-12 of ``scale`` (the inputs' size) near zero."""
    if not (np.array_equal(np.isnan(new), np.isnan(ref)) and new.shape == ref.shape):
        return False
    ok = np.isnan(ref) | (np.abs(new - ref) <= TOL * np.maximum(np.abs(ref), scale))
    return bool(np.all(ok))


def _rotation(rng: np.random.Generator) -> FloatArray:
    R = Rotation.from_rotvec(rng.normal(size=3) * rng.choice([1e-9, 1.0, 3.0])).as_matrix()
    kind = rng.integers(4)
    if kind == 1:  # a rotation off by rounding: not orthonormal
        R = R + rng.normal(size=(3, 3)) * 1e-15
    elif kind == 2:  # any matrix at all (the pipeline does not require a rotation)
        R = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3)
    T = np.eye(4)
    T[:3, :3] = R
    return T[:3, :3]  # a non-contiguous view, as the controller passes


def _reading(rng: np.random.Generator, limits: FloatArray) -> FloatArray:
    kind = rng.integers(8)
    if kind == 0:
        return np.zeros(6)
    w = rng.normal(size=6) * limits * rng.choice([1e-4, 1e-2, 0.1, 0.4])
    if kind == 1:  # saturated on one axis (or exactly at the limit, which is not saturated)
        i = rng.integers(6)
        w[i] = limits[i] * rng.choice([-1.0, 1.0]) * rng.choice([1.0, 1.0 + 1e-12, 1.5, 1e6])
    elif kind == 2:
        w[rng.integers(6)] = rng.choice([math.nan, math.inf, -math.inf])
    return w


def _dt(rng: np.random.Generator) -> float:
    return float(rng.choice([0.01 + rng.normal() * 1e-4, 0.0, -0.01, 1e-7, 0.5, 1e3, 0.002]))


# --------------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(PARAMS))
def test_process_equals_the_reference_over_random_readings_poses_and_dt(name: str) -> None:
    params = PARAMS[name]
    rng = np.random.default_rng(sorted(PARAMS).index(name))
    new, ref = WrenchPipeline(params), ReferenceWrenchPipeline(params)
    limits = ref._limits.copy()
    R0 = _rotation(rng)
    tare_reading = ref.gravity_wrench_ft(R0) + rng.normal(size=6)
    new.tare(tare_reading, R0)
    ref.tare(tare_reading, R0)
    assert _same_bits(new.bias_ft, ref.bias_ft)
    faults, scale = 0, 0.0
    for k in range(1500):
        R = _rotation(rng)
        r = rng.normal(size=3) * rng.choice([0.0, 0.05, 1.0])
        w, dt = _reading(rng, limits), _dt(rng)
        got, expected = new.process(w, R, r, dt), ref.process(w, R, r, dt)
        assert (got.saturated, got.non_finite) == (expected.saturated, expected.non_finite)
        assert _same_bits(got.raw_compensated, expected.raw_compensated)
        assert _same_bits(new.gravity_wrench_ft(R), ref.gravity_wrench_ft(R))
        if not expected.fault:  # the size of the terms R @ v sums (the low-pass remembers it)
            size = float(np.abs(expected.raw_compensated).max()) * float(np.abs(R).max())
            scale = max(scale, size * (1.0 + float(np.abs(r).max())))
        for field in ("wrench_grasp", "wrench_grasp_unfiltered"):
            a, b = getattr(got, field), getattr(expected, field)
            assert _close(a, b, scale), (k, field, a.tolist(), b.tolist())
        faults += got.fault
        if k % 500 == 499:
            new.reset()
            ref.reset()
            scale = 0.0
    assert 100 < faults < 1000  # the sequence did exercise the fault path, and not only that


def test_the_deadband_is_exactly_zero_inside_the_band_and_equals_the_reference_outside() -> None:
    rng = np.random.default_rng(7)
    for _ in range(2000):
        n = int(rng.integers(0, 8))
        v = rng.normal(size=n) * 10.0 ** rng.uniform(-5, 5)
        width = float(rng.choice([0.0, 1e-3, 1.0, 50.0]) * rng.uniform(0.5, 2.0))
        got, expected = continuous_deadband(v, width), reference_continuous_deadband(v, width)
        if np.linalg.norm(v) <= width * (1.0 - 1e-12):
            assert _same_bits(got, expected)  # +0.0 everywhere
        else:
            assert _close(got, expected, float(np.abs(v).max(initial=0.0)))


def _outcome(call: Callable[[], object]) -> object:
    try:
        call()
    except (InputError, TypeError) as exc:
        return type(exc), str(exc)
    return None


R_OK, P_OK = np.eye(3), np.zeros(3)


@pytest.mark.parametrize(
    ("method", "args"),
    [
        ("process", (np.zeros(5), R_OK, P_OK, 0.01)),
        ("process", ("abc", R_OK, P_OK, 0.01)),
        ("process", (np.zeros(6), np.eye(4), P_OK, 0.01)),
        ("process", (np.zeros(6), [[1, 0, 0], [0, 1, 0], [0, 0, "z"]], P_OK, 0.01)),
        ("process", (np.zeros(6), R_OK, np.zeros(2), 0.01)),
        ("process", (np.zeros(6), np.diag([1.0, math.nan, 1.0]), P_OK, 0.01)),
        ("process", (np.zeros(6), R_OK, [0.0, math.inf, 0.0], 0.01)),
        ("process", (np.zeros(6), R_OK, P_OK, math.nan)),
        ("process", (np.zeros(6), R_OK, P_OK, -math.inf)),
        ("process", (np.zeros(6), R_OK, P_OK, None)),  # math.isfinite raises TypeError
        ("process", (np.zeros(6), np.diag([1.0, math.nan, 1.0]), P_OK, None)),
        ("tare", ([0.0, 0.0, math.nan, 0.0, 0.0, 0.0], R_OK)),
        ("tare", ([0.0, 0.0, 400.0, 0.0, 0.0, 0.0], R_OK)),
        ("tare", ([0.0, 0.0, 0.0, 0.0, -28.6, 0.0], R_OK)),
        ("tare", (np.zeros(6), np.eye(2))),
        ("tare", (np.zeros(7), R_OK)),
        ("gravity_wrench_ft", (np.zeros((3,)),)),
    ],
)
def test_bad_inputs_fail_with_the_reference_error_and_message(method: str, args: tuple) -> None:
    new, ref = WrenchPipeline(WrenchParams()), ReferenceWrenchPipeline(WrenchParams())
    expected = _outcome(lambda: getattr(ref, method)(*args))
    assert expected is not None
    assert _outcome(lambda: getattr(new, method)(*args)) == expected
