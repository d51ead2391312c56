"""Reference: :class:`loadshare.variable_admittance.VariableAdmittance` as it was before its law's
step became one compiled call (issue 16, session 13): the schedule, the level's window (a deque)
and the tank in Python around the compiled base step (``loadshare.variable_admittance``'s
docstring has the law). Kept to check the compiled law against, step by step, to the bit."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import ArrayLike

from loadshare._variable_admittance_kernels import (
    variable_base_step,
    variable_base_step_band,
)
from loadshare.admittance import AdmittanceResult, TwoMassAdmittance
from loadshare.arrays import FloatArray
from loadshare.variable_admittance import TankStep
from loadshare.variable_admittance import VariableAdmittance as CompiledAdmittance
from reference.variable_admittance import VariableAdmittance as NumpyReference


class VariableAdmittance(CompiledAdmittance):
    """The law's state, schedule, window and step as they were; the parameters, the push rail and
    the read-outs are the present class's (unchanged by the session)."""

    def reset(self) -> None:
        """Thesis damping (λ = 1), the tank at its initial level, the power filter at zero."""
        self._lam = 1.0
        self._tank_j = self._p.tank_initial_j
        self._tank_min_seen_j = self._tank_j
        self._p_filt = 0.0
        self._p_rate = 0.0
        self._balance = (0.0, 0.0, 0.0, 0.0)  # (the present class's last_balance reads it)
        self._rail: FloatArray | None = None
        self._last_scale = np.ones(3)
        self._window: deque[tuple[float, float]] = deque()  # (h, λ) of the last level_window_s
        self._sums = (0.0, 0.0, 0)  # Σh, Σhλ over the window (with fall_window_s) and steps since
        self._applied = 1.0
        self._band = np.zeros(3)  # f̃ per base axis: the light band's filter state

    @property
    def intent_level(self) -> float:
        """λ ∈ [0, 1]: 1 is the thesis damping, 0 the floor."""
        return self._lam

    @property
    def applied_level(self) -> float:
        """The level the damping of the last step used: λ averaged over ``level_window_s``."""
        return self._applied

    def smooth(self, lam: float, h: float) -> float:
        """Add λ of a step of length ``h`` to the window and return the window's time-weighted mean.

        A moving average of a rate-limited level keeps its bounds and its rate limits, reaches a
        constant level exactly (the thesis step to the bit at λ = 1) and removes the ripple a
        clearance updated only at the scan rate (40 Hz) would put on λ_obs near walls.
        """
        window = self._window
        window.append((h, lam))
        short_s, fall_s = self._p.level_window_s, self._p.fall_window_s
        if fall_s <= short_s:
            total = sum(step for step, _ in window)
            while len(window) > 1 and total - window[0][0] >= short_s - 1e-12:
                total -= window.popleft()[0]
            self._applied = sum(step * level for step, level in window) / sum(
                step for step, _ in window
            )
            return self._applied
        # a fall is followed over the longer window (its corners rounded), a rise over the short
        # one (the newest entries): the larger of the two means. The long window holds 300 steps
        # at 500 Hz, so its sums run along (resummed exactly every 4096 steps and on a change)
        self._sums = (self._sums[0] + h, self._sums[1] + h * lam, self._sums[2] + 1)
        if self._sums[2] >= 4096:
            self._resum()
        while len(window) > 1 and self._sums[0] - window[0][0] >= fall_s - 1e-12:
            step, level = window.popleft()
            self._sums = (self._sums[0] - step, self._sums[1] - step * level, self._sums[2])
        weight = level_sum = 0.0
        for step, level in reversed(window):
            if weight > 0.0 and weight >= short_s - 1e-12:
                break
            weight += step
            level_sum += step * level
        short = level_sum / weight
        long = self._sums[1] / self._sums[0]
        # the short mean exactly where the two agree (a constant level: 1 is the thesis to the bit)
        self._applied = short if long - short <= 1e-12 else min(1.0, long)
        return self._applied

    def _resum(self) -> None:
        """The long window's running sums (Σh, Σhλ, steps since) summed afresh from the window."""
        self._sums = (sum(step for step, _ in self._window),
                      sum(step * level for step, level in self._window), 0)

    @property
    def tank_energy_j(self) -> float:
        """The tank's level [J]."""
        return self._tank_j

    @property
    def tank_min_j(self) -> float:
        """The lowest level the tank reached since the last :meth:`reset` [J]."""
        return self._tank_min_seen_j

    # the schedule has not changed since the numpy reference (the same attributes)
    schedule = NumpyReference.schedule

    def step(
        self,
        admittance: TwoMassAdmittance,
        wrench_ext: ArrayLike,
        wrench_obs: ArrayLike,
        dt_s: float,
        pose_odom: ArrayLike | None = None,
        twist_measured: ArrayLike | None = None,
        clearance_m: float | None = None,
    ) -> AdmittanceResult:
        """``VariableAdmittance.step`` as it was (arguments and result the same)."""
        w0 = admittance.base_twist()  # (vx, vy, wz) of the virtual base before the step
        f_ext = np.asarray(wrench_ext, dtype=np.float64)
        f_obs = np.asarray(wrench_obs, dtype=np.float64)
        if pose_odom is not None:
            f_obs = f_obs + self.rail_wrench(f_ext, w0, np.asarray(pose_odom, dtype=np.float64))
        res = admittance.step(f_ext, f_obs, dt_s)
        h = res.dt_s
        v_law = w0 if twist_measured is None else np.asarray(twist_measured, dtype=np.float64)
        lam = self.schedule(f_ext, v_law, h, np.asarray(wrench_obs, dtype=np.float64), clearance_m)
        level = self.smooth(lam, h)
        # a compiled step on the three base axes: φ = exp(−h D/M), the drive's held input, the
        # scale, the tank's balance (or the thesis step when the tank cannot pay) and the new twist
        if self._band_on:
            w1, s, port, harvest, injection, kinetic, refused, self._band = (
                variable_base_step_band(
                    w0, res.twist_base_des, h, self._active, self._d_th, self._m_th,
                    self._f_min, self._push_scale, level, self._rail is not None, self._tank_j,
                    self._p.tank_min_j, self._p.harvest_fraction, self._tau, self._band))
        else:
            self._band = np.zeros(3)
            w1, s, port, harvest, injection, kinetic, refused = variable_base_step(
                w0, res.twist_base_des, h, self._active, self._d_th, self._m_th, self._f_min,
                self._push_scale, level, self._rail is not None, self._tank_j,
                self._p.tank_min_j, self._p.harvest_fraction)
        balance = TankStep(port, harvest, injection, kinetic)
        if refused:
            self._lam = self._applied = 1.0
            self._window.clear()
            self._window.append((h, 1.0))
            self._resum()
        self._tank_j = min(
            self._p.tank_max_j, self._tank_j + balance.harvest_j - balance.injection_j
        )
        self._tank_min_seen_j = min(self._tank_min_seen_j, self._tank_j)
        self._last_scale = s
        admittance.set_base_twist(w1)
        self._balance = (balance.port_j, balance.harvest_j, balance.injection_j, balance.kinetic_j)
        res.twist_base_des = w1
        return res
