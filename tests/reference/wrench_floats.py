"""Test-only: the F/T pipeline of :mod:`loadshare.wrench` in Python floats, as it was before its
compiled step (issue 16, session 16), copied unchanged apart from its name; ``tests/test_wrench.py``
checks the compiled pipeline against it to the bit."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from loadshare.arrays import FloatArray
from loadshare.errors import InputError
from loadshare.params import WrenchParams
from loadshare.wrench import WrenchResult


def _deadband(v: list[float], width: float) -> list[float]:
    """:func:`continuous_deadband` on a list of floats."""
    n = math.sqrt(sum([x * x for x in v]))
    if n <= width:
        return [0.0] * len(v)
    k = (n - width) / n
    return [x * k for x in v]


def _as_shape(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape != shape:
        raise InputError(f"{name}: shape {out.shape} is not the required {shape}")
    return out


class FloatsWrenchPipeline:
    """Stateful F/T pipeline (bias, low-pass state). See the module docstring for the stages.

    Args:
        params: pipeline parameters (payload, deadband, cutoff, saturation).
    """

    def __init__(self, params: WrenchParams) -> None:
        self._params = params
        self._com_ft = tuple(float(c) for c in params.payload_com_m)
        self._weight_n = params.payload_mass_kg * params.gravity_mps2
        force_n = params.saturation_force_n * params.saturation_fraction
        torque_nm = params.saturation_torque_nm * params.saturation_fraction
        self._limits = [force_n] * 3 + [torque_nm] * 3
        self._bias_ft = [0.0] * 6
        self._filtered = [0.0] * 6

    @property
    def params(self) -> WrenchParams:
        """The parameters this pipeline was built with."""
        return self._params

    @property
    def bias_ft(self) -> FloatArray:
        """(6,) [N, N·m] the stored bias in ``ft_sensor`` axes (a copy; zeros before any tare)."""
        return np.array(self._bias_ft)

    def gravity_wrench_ft(self, R_base_ft: ArrayLike) -> FloatArray:
        """The payload's weight as the sensor reads it, in ``ft_sensor`` axes, about its origin.

        Args:
            R_base_ft: (3, 3) orientation of ``ft_sensor`` in ``base_link`` (gravity-aligned).

        Returns:
            (6,) [N, N·m] ``(R_base_ftᵀ (0, 0, −m g), c × f)``.
        """
        R = _as_shape("R_base_ft", R_base_ft, (3, 3))
        return np.array(self._gravity_ft(R[2].tolist()))

    def _gravity_ft(self, R_row_z: list[float]) -> list[float]:
        # Rᵀ (0, 0, −m g) is −m g times the third row of R
        w = -self._weight_n
        f = [w * R_row_z[0], w * R_row_z[1], w * R_row_z[2]]
        return f + _cross(self._com_ft, f)

    def saturated(self, wrench_ft: ArrayLike) -> bool:
        """True when the raw (6,) reading [N, N·m] is beyond the saturation limit on some axis."""
        return self._saturated(_as_shape("wrench_ft", wrench_ft, (6,)).tolist())

    def _saturated(self, w: list[float]) -> bool:
        # any |w_i| > limit_i, without a generator
        return any(map(float.__lt__, self._limits, map(abs, w)))

    def tare(self, wrench_ft: ArrayLike, R_base_ft: ArrayLike) -> None:
        """Store the bias so that ``wrench_ft`` at ``R_base_ft`` reads zero after compensation.

        Call it with nobody touching the tool (e.g. right after grasping). The payload's weight is
        predicted and kept out of the bias, so the payload keeps reading zero when the wrist turns.

        Args:
            wrench_ft: (6,) [N, N·m] raw reading, ``ft_sensor`` axes.
            R_base_ft: (3, 3) orientation of ``ft_sensor`` in ``base_link`` at that reading.

        Raises:
            InputError: if the reading is not finite or saturated (a bias from it would be wrong).
        """
        w = _as_shape("wrench_ft", wrench_ft, (6,)).tolist()
        if not all(map(math.isfinite, w)):
            raise InputError(f"wrench_ft = {w}: tare needs a finite reading")
        if self._saturated(w):
            raise InputError(
                f"wrench_ft = {w}: tare needs a reading within ±{self._limits} (not saturated)"
            )
        R = _as_shape("R_base_ft", R_base_ft, (3, 3))
        g = self._gravity_ft(R[2].tolist())
        self._bias_ft = [wi - gi for wi, gi in zip(w, g, strict=True)]

    def reset(self) -> None:
        """Clear the low-pass state (back to rest at zero); the bias is kept."""
        self._filtered = [0.0] * 6

    def process(
        self,
        wrench_ft: ArrayLike,
        R_base_ft: ArrayLike,
        p_ft_grasp_base: ArrayLike,
        dt_s: float,
    ) -> WrenchResult:
        """Turn one raw reading into F_ext in the control frame (docs/spec.md §5.1).

        Args:
            wrench_ft: (6,) [N, N·m] raw reading, ``ft_sensor`` axes, about the sensor origin.
            R_base_ft: (3, 3) orientation of ``ft_sensor`` in ``base_link``.
            p_ft_grasp_base: (3,) [m] ``ft_sensor`` origin minus ``grasp`` origin, base axes.
            dt_s: [s] time since the previous reading (the low-pass uses it; <= 0 holds the output).

        Returns:
            The :class:`WrenchResult`.

        Raises:
            InputError: on wrongly shaped arrays, non-finite pose inputs or a non-finite ``dt_s``.
        """
        w = _as_shape("wrench_ft", wrench_ft, (6,)).tolist()
        R = _as_shape("R_base_ft", R_base_ft, (3, 3)).tolist()
        r = _as_shape("p_ft_grasp_base", p_ft_grasp_base, (3,)).tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        px, py, pz = r
        if not (all(map(math.isfinite, (*R[0], *R[1], *R[2], *r))) and math.isfinite(dt_s)):
            raise InputError(f"R_base_ft, p_ft_grasp_base, dt_s = {R}, {r}, {dt_s}: must be finite")
        g = self._gravity_ft(R[2])
        compensated = [wi - bi - gi for wi, bi, gi in zip(w, self._bias_ft, g, strict=True)]
        non_finite = not all(map(math.isfinite, w))
        saturated = (not non_finite) and self._saturated(w)
        if non_finite or saturated:
            return WrenchResult(
                np.zeros(6), saturated, non_finite, np.array(compensated), np.zeros(6)
            )

        # f_c = R f_s, m_c = R m_s + r × f_c (the products and sums of numpy's R @ v; BLAS may
        # add them in another order, which changes the last bit)
        fs0, fs1, fs2, ms0, ms1, ms2 = compensated
        fx = r00 * fs0 + r01 * fs1 + r02 * fs2
        fy = r10 * fs0 + r11 * fs1 + r12 * fs2
        fz = r20 * fs0 + r21 * fs1 + r22 * fs2
        m_c = [
            r00 * ms0 + r01 * ms1 + r02 * ms2 + (py * fz - pz * fy),
            r10 * ms0 + r11 * ms1 + r12 * ms2 + (pz * fx - px * fz),
            r20 * ms0 + r21 * ms1 + r22 * ms2 + (px * fy - py * fx),
        ]
        p = self._params
        unfiltered = _deadband([fx, fy, fz], p.deadband_force_n) + _deadband(
            m_c, p.deadband_torque_nm
        )
        if p.lowpass_cutoff_hz > 0.0:
            alpha = -math.expm1(-2.0 * math.pi * p.lowpass_cutoff_hz * max(dt_s, 0.0))
            y = self._filtered
            self._filtered = [yi + alpha * (xi - yi) for xi, yi in zip(unfiltered, y, strict=True)]
            out = np.array(self._filtered)
        else:
            out = np.array(unfiltered)
        return WrenchResult(out, False, False, np.array(compensated), np.array(unfiltered))


def _cross(a: tuple[float, ...] | list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
