"""F/T wrench pipeline: raw ``ft_sensor`` reading to the external wrench F_ext in the control frame.

Implements docs/spec.md §5.1, the input F_ext of (6.4). Stages, in order:

1. **Saturation check** on the raw reading: any axis beyond ``saturation_fraction`` of the FT 300
   range (±300 N, ±30 N·m) is a fault, not a command. A non-finite reading (NaN/Inf) is a fault
   too. On a fault the output is zeros and the filter state is left as it was, so the fault
   leaves no trace once it clears.
2. **Bias** (tare) and **payload gravity** removal, in ``ft_sensor`` axes. The payload (gripper,
   and whatever it holds when tared) weighs ``(0, 0, −m g)`` in base axes (the base is planar, so
   base axes are gravity-aligned); in sensor axes that is ``f_g = R_base_ftᵀ (0, 0, −m g)``
   acting at the centre of mass ``c`` (sensor frame), giving ``m_g = c × f_g``. The weight vector
   therefore rotates with the wrist. ``tare`` stores ``bias = raw − (f_g, m_g)``, so after a tare
   the payload reads zero at any wrist orientation. ``payload_mass_kg = 0`` turns gravity
   compensation off (plain bias removal).
3. **Adjoint** to the control frame (origin ``grasp``, axes ``base_link``):
   ``f_c = R f_s``, ``m_c = R m_s + r × f_c`` with ``r = p_ft − p_grasp`` in base axes (moving the
   reference point of a wrench from the sensor origin to the grasp origin).
4. **Continuous deadband** on the force vector and on the torque vector separately:
   ``out = v · max(0, |v| − d) / |v|``. It shrinks the vector's norm by ``d`` and keeps its
   direction; the output is zero inside the band and grows from zero at the threshold (a plain
   "zero below ``d``" dead zone would jump by ``d`` there, which the admittance feels as a kick).
5. **First-order low-pass** with the measured ``dt``, exactly discretised for an input held over
   the step: ``y ← y + α (x − y)``, ``α = 1 − exp(−2π f_c dt)``. The filter starts at rest (zero),
   so its step response at the sample times is exactly ``1 − exp(−2π f_c t)``. ``f_c = 0``
   disables it.

The stages run in one compiled call (:func:`~loadshare._wrench_kernels.wrench_step`, issue 16):
the reading, the rotation and the lever arm are 6, 9 and 3 numbers, where each numpy operation (and
each line of Python) would cost more than the arithmetic it does. Its floats are those of the
Python-float pipeline it replaced (``tests/reference/wrench_floats.py``), to the bit.

Convention: the sensor reports the wrench that the tool side (gripper, board, human) exerts on
the sensor, in ``ft_sensor`` axes, about the ``ft_sensor`` origin. A human pulling the board
forward thus gives ``+x`` force in the control frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare._wrench_kernels import (
    K_LIMITS,
    N_CONSTS,
    NOT_FINITE,
    OK,
    SATURATED,
    deadband,
    gravity_ft,
    wrench_step,
)
from loadshare.arrays import FloatArray, all_finite
from loadshare.errors import InputError
from loadshare.params import WrenchParams


@dataclass
class WrenchResult:
    """Output of one :meth:`WrenchPipeline.process` call.

    Attributes:
        wrench_grasp: (6,) [N, N·m] F_ext in the control frame (origin ``grasp``, axes
            ``base_link``) after tare, gravity compensation, adjoint, deadband and low-pass; zeros
            on a fault.
        saturated: the raw reading exceeds ``saturation_fraction`` of the range on some axis.
        non_finite: the raw reading contains NaN or Inf.
        raw_compensated: (6,) [N, N·m] raw − bias − payload gravity, ``ft_sensor`` axes, about the
            sensor origin (before the adjoint); NaN where the reading was not finite.
        wrench_grasp_unfiltered: (6,) [N, N·m] after the deadband, before the low-pass; zeros on a
            fault.
    """

    wrench_grasp: FloatArray
    saturated: bool
    non_finite: bool
    raw_compensated: FloatArray
    wrench_grasp_unfiltered: FloatArray

    @property
    def fault(self) -> bool:
        """True when the reading was rejected (saturated or not finite)."""
        return self.saturated or self.non_finite


def continuous_deadband(v: FloatArray, width: float) -> FloatArray:
    """Shrink the norm of ``v`` by ``width``, keeping its direction; zero inside the band.

    ``out = v · max(0, |v| − width) / |v|``: continuous at ``|v| = width`` (no jump).

    Args:
        v: vector (any length).
        width: deadband half-width (same unit as ``v``), >= 0.

    Returns:
        The deadbanded vector (a new array).
    """
    return deadband(np.ascontiguousarray(v, dtype=np.float64).reshape(-1), float(width))


def _as_shape(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: must contain numbers only") from None
    if out.shape != shape:
        raise InputError(f"{name}: shape {out.shape} is not the required {shape}")
    return out


class WrenchPipeline:
    """Stateful F/T pipeline (bias, low-pass state). See the module docstring for the stages.

    Args:
        params: pipeline parameters (payload, deadband, cutoff, saturation).
    """

    def __init__(self, params: WrenchParams) -> None:
        self._params = params
        force_n = params.saturation_force_n * params.saturation_fraction
        torque_nm = params.saturation_torque_nm * params.saturation_fraction
        self._consts = np.array([
            params.payload_mass_kg * params.gravity_mps2, *params.payload_com_m,
            force_n, force_n, force_n, torque_nm, torque_nm, torque_nm,
            params.deadband_force_n, params.deadband_torque_nm, params.lowpass_cutoff_hz,
        ], dtype=np.float64)  # (_wrench_kernels.K_* entries)
        assert self._consts.size == N_CONSTS
        self._bias_ft = np.zeros(6)
        self._filtered = np.zeros(6)

    @property
    def params(self) -> WrenchParams:
        """The parameters this pipeline was built with."""
        return self._params

    @property
    def bias_ft(self) -> FloatArray:
        """(6,) [N, N·m] the stored bias in ``ft_sensor`` axes (a copy; zeros before any tare)."""
        return self._bias_ft.copy()

    def gravity_wrench_ft(self, R_base_ft: ArrayLike) -> FloatArray:
        """The payload's weight as the sensor reads it, in ``ft_sensor`` axes, about its origin.

        Args:
            R_base_ft: (3, 3) orientation of ``ft_sensor`` in ``base_link`` (gravity-aligned).

        Returns:
            (6,) [N, N·m] ``(R_base_ftᵀ (0, 0, −m g), c × f)``.
        """
        return gravity_ft(_as_shape("R_base_ft", R_base_ft, (3, 3)), self._consts)

    def saturated(self, wrench_ft: ArrayLike) -> bool:
        """True when the raw (6,) reading [N, N·m] is beyond the saturation limit on some axis."""
        return self._saturated(_as_shape("wrench_ft", wrench_ft, (6,)).tolist())

    def _saturated(self, w: list[float]) -> bool:
        # any |w_i| > limit_i, without a generator
        return any(map(float.__lt__, self._consts[K_LIMITS:K_LIMITS + 6].tolist(), map(abs, w)))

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
        w = _as_shape("wrench_ft", wrench_ft, (6,))
        listed = w.tolist()
        if not all(map(math.isfinite, listed)):
            raise InputError(f"wrench_ft = {listed}: tare needs a finite reading")
        if self._saturated(listed):
            limits = self._consts[K_LIMITS:K_LIMITS + 6].tolist()
            raise InputError(
                f"wrench_ft = {listed}: tare needs a reading within ±{limits} (not saturated)"
            )
        self._bias_ft = w - self.gravity_wrench_ft(R_base_ft)

    def reset(self) -> None:
        """Clear the low-pass state (back to rest at zero); the bias is kept."""
        self._filtered = np.zeros(6)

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
        w = _as_shape("wrench_ft", wrench_ft, (6,))
        R = _as_shape("R_base_ft", R_base_ft, (3, 3))
        r = _as_shape("p_ft_grasp_base", p_ft_grasp_base, (3,))
        if not (all_finite(R) and all_finite(r) and math.isfinite(dt_s)):
            raise InputError(
                f"R_base_ft, p_ft_grasp_base, dt_s = {R.tolist()}, {r.tolist()}, {dt_s}: "
                "must be finite"
            )
        code, out, compensated, unfiltered, self._filtered = wrench_step(
            w, R, r, float(dt_s), self._bias_ft, self._filtered, self._consts)
        if code != OK:  # a fault leaves the filter as it was
            return WrenchResult(np.zeros(6), code == SATURATED, code == NOT_FINITE, compensated,
                                np.zeros(6))
        return WrenchResult(out, False, False, compensated, unfiltered)


