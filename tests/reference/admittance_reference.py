"""Test-only: :class:`loadshare.admittance.TwoMassAdmittance` before the per-step cost was cut
(``Φ @ s + Γ @ u`` with numpy), copied unchanged apart from its name and without the analysis
methods it does not need; ``tests/test_admittance_kernels.py`` checks the compiled step against it.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from loadshare.admittance import BASE_AXES, AdmittanceResult, AdmittanceState
from loadshare.arrays import finite_vector as _vec
from loadshare.errors import InputError
from loadshare.params import AdmittanceParams

FloatArray = NDArray[np.float64]
_N_STATE = 15
_N_INPUT = 9
_STATE_AXIS = (*range(6), *range(6), *BASE_AXES)
_INPUT_AXIS = (*range(6), *BASE_AXES)
_COARSE_US = 100


class ReferenceTwoMassAdmittance:
    def __init__(self, params: AdmittanceParams, cache_size: int = 64) -> None:
        if cache_size < 1:
            raise InputError(f"cache_size = {cache_size!r}: must be >= 1")
        self._params = params
        self._cache_size = int(cache_size)
        self._cache: OrderedDict[int, tuple[FloatArray, FloatArray]] = OrderedDict()
        self._pieces: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._A, self._B = self._continuous_system()
        self._discretisations = 0
        self._s = np.zeros(_N_STATE)

    @property
    def state(self) -> AdmittanceState:
        w = np.zeros(6)
        w[list(BASE_AXES)] = self._s[12:]
        return AdmittanceState(self._s[:6].copy(), self._s[6:12].copy(), w)

    def reset(self, x_error: ArrayLike | None = None) -> None:
        self._s = np.zeros(_N_STATE)
        if x_error is not None:
            self._s[:6] = _vec("x_error", x_error, 6)

    def step(
        self,
        wrench_ext: ArrayLike,
        wrench_obs: ArrayLike,
        dt_s: float,
    ) -> AdmittanceResult:
        f_ext = _vec("wrench_ext", wrench_ext, 6)
        f_obs = _vec("wrench_obs", wrench_obs, 3)
        dt_raw = float(dt_s)
        if math.isnan(dt_raw):
            raise InputError(
                f"dt_s = {dt_s!r}: must be a number (it is clamped to "
                f"[{self._params.dt_min_s}, {self._params.dt_max_s}])"
            )
        p = self._params
        clamped = dt_raw < p.dt_min_s or dt_raw > p.dt_max_s
        key = max(1, round(min(max(dt_raw, p.dt_min_s), p.dt_max_s) * 1e6))
        phi, gamma, computed = self._lookup(key)
        u = np.concatenate([f_ext, f_obs])
        self._s = phi @ self._s + gamma @ u
        return AdmittanceResult(
            twist_base_des=self._s[12:].copy(),
            twist_ee_rel_des=self._s[6:12].copy(),
            x_error=self._s[:6].copy(),
            dt_s=key * 1e-6,
            dt_clamped=clamped,
            expm_computed=computed,
        )

    def _continuous_system(self) -> tuple[FloatArray, FloatArray]:
        p = self._params
        A = np.zeros((_N_STATE, _N_STATE))
        B = np.zeros((_N_STATE, _N_INPUT))
        for i in range(6):
            m = p.mass_ee[i]
            A[i, 6 + i] = 1.0
            A[6 + i, i] = -p.stiffness[i] / m
            A[6 + i, 6 + i] = -(p.damping_coupling[i] + p.damping_ee[i]) / m
            B[6 + i, i] = 1.0 / m
        for j, i in enumerate(BASE_AXES):
            m = p.mass_base[i]
            A[12 + j, i] = p.stiffness[i] / m
            A[12 + j, 6 + i] = p.damping_coupling[i] / m
            A[12 + j, 12 + j] = -p.damping_base[i] / m
            B[12 + j, 6 + j] = 1.0 / m
        return A, B

    def _discretise(self, dt_s: float) -> tuple[FloatArray, FloatArray]:
        n = _N_STATE + _N_INPUT
        aug = np.zeros((n, n))
        aug[:_N_STATE, :_N_STATE] = self._A * dt_s
        aug[:_N_STATE, _N_STATE:] = self._B * dt_s
        E = scipy.linalg.expm(aug)
        state_axis, input_axis = np.array(_STATE_AXIS), np.array(_INPUT_AXIS)
        phi = np.where(state_axis[:, None] == state_axis, E[:_N_STATE, :_N_STATE], 0.0)
        gamma = np.where(state_axis[:, None] == input_axis, E[:_N_STATE, _N_STATE:], 0.0)
        return phi, gamma

    def _lookup(self, key_us: int) -> tuple[FloatArray, FloatArray, bool]:
        entry = self._cache.get(key_us)
        if entry is not None:
            self._cache.move_to_end(key_us)
            return entry[0], entry[1], False
        before = self._discretisations
        coarse_us, fine_us = divmod(key_us, _COARSE_US)
        phi_c, gamma_c = self._piece(coarse_us * _COARSE_US)
        phi_f, gamma_f = self._piece(fine_us)
        phi = phi_c @ phi_f
        gamma = phi_c @ gamma_f + gamma_c
        self._cache[key_us] = (phi, gamma)
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return phi, gamma, self._discretisations > before

    def _piece(self, length_us: int) -> tuple[FloatArray, FloatArray]:
        if length_us == 0:
            return np.eye(_N_STATE), np.zeros((_N_STATE, _N_INPUT))
        entry = self._pieces.get(length_us)
        if entry is None:
            entry = self._discretise(length_us * 1e-6)
            self._discretisations += 1
            self._pieces[length_us] = entry
        return entry
