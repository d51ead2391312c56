"""Test-only: the F/T pipeline of :mod:`loadshare.wrench` before the per-step cost was cut (numpy
arrays throughout), copied unchanged apart from their names; ``tests/test_wrench.py`` checks the
plain-float pipeline against it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.arrays import all_finite
from loadshare.errors import InputError
from loadshare.params import WrenchParams
from loadshare.wrench import WrenchResult

FloatArray = NDArray[np.float64]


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
