"""Reference: :mod:`loadshare.variable_admittance` as it was before its scalar per-step arithmetic
(issue 16), numpy on the 3-vectors of the base axes. Kept to check the scalar law against it to the bit
on seeded random inputs (``tests/test_variable_admittance_kernels.py``).
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare.admittance import BASE_AXES, AdmittanceResult, TwoMassAdmittance
from loadshare.arrays import FloatArray
from loadshare.params import AdmittanceParams, ControllerParams, VariableAdmittanceParams


def variable_enabled(params: ControllerParams) -> bool:
    """Whether the variable base admittance runs: ``enabled``, or by the model when it is null."""
    flag = params.admittance.variable.enabled
    return params.obstacle.model == "field" if flag is None else bool(flag)


@dataclass(frozen=True)
class TankStep:
    """The energy balance of one step (per axis sums) [J].

    Attributes:
        port_j: ∫ u_b·w dt, energy the drive put into the base (negative: the base gave energy back).
        harvest_j: σ D_th ∫ w² dt, stored from the thesis damper's dissipation.
        injection_j: ∫ (1/s − 1) u_b w dt, paid by the tank for the lowered damping.
        kinetic_j: ½ M_th (w'² − w²), the change of the base's (thesis-mass) kinetic energy.
    """

    port_j: float
    harvest_j: float
    injection_j: float
    kinetic_j: float


def step_integrals(
    w0: FloatArray, u: FloatArray, s: FloatArray, mass: FloatArray, damping: FloatArray, h: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact state and integrals of ``s M ẇ = −s D w + u`` over ``h`` with ``u``, ``s`` held.

    Args:
        w0: (n,) velocity at the start [m/s or rad/s].
        u: (n,) held drive [N or N·m].
        s: (n,) scale of mass and damping (> 0).
        mass: (n,) thesis mass M_th (> 0); damping: (n,) thesis damping D_th (> 0).
        h: step [s].

    Returns:
        ``(w1, ∫w dt, ∫w² dt)``, each (n,).
    """
    a = damping / mass
    phi = np.exp(-a * h)
    w_inf = u / (s * damping)
    delta = w0 - w_inf
    e1 = -np.expm1(-a * h) / a
    e2 = -np.expm1(-2.0 * a * h) / (2.0 * a)
    int_w = w_inf * h + delta * e1
    int_w2 = w_inf * w_inf * h + 2.0 * w_inf * delta * e1 + delta * delta * e2
    return w_inf + delta * phi, int_w, int_w2


def fall_drive(along_n: float, power_rate_wps: float, p: VariableAdmittanceParams) -> float:
    """g ∈ [0, 1]: the share of the full fall rate the law takes (continuous, so it cannot chatter).

    ``g = clip(2 u/F_engage − 1, 0, 1) · clip(2 + dP̃/dt / Ṗ_tol, 0, 1)``: a full fall for a pull
    along the motion of at least ``engage_force_n`` with F·v not falling faster than
    ``power_rate_tolerance_wps``, none below half that pull or with F·v falling at twice that
    rate, linear in between.

    Args:
        along_n: u = F·v/|v|, the pull along the motion [N].
        power_rate_wps: dP̃/dt, the rate of the low-passed power F·v [W/s].
        p: the variable-admittance parameters.
    """
    pull = (
        min(1.0, max(0.0, 2.0 * along_n / p.engage_force_n - 1.0))
        if p.engage_force_n > 0
        else (1.0 if along_n > 0.0 else 0.0)
    )
    tol = p.power_rate_tolerance_wps
    easing = (
        min(1.0, max(0.0, 2.0 + power_rate_wps / tol)) if tol > 0 else float(power_rate_wps >= 0)
    )
    return pull * easing


def obstacle_level(
    wrench_obs: ArrayLike | None, clearance_m: float | None, p: VariableAdmittanceParams
) -> float:
    """λ_obs ∈ [0, 1]: the lowest intent level the law may hold near obstacles.

    ``λ_obs = max(clip((d_on + b − d)/b, 0, 1), clip(|F_obs|/F_on, 0, 1))`` with d the clearance,
    d_on = ``obstacle_clearance_m``, b = ``obstacle_band_m`` (b = 0: a step at d_on) and |F_obs|
    the planar obstacle force or |τ_obs| over a 0.5 m lever, F_on = ``obstacle_force_n``: the
    thesis damping (λ = 1) below d_on or above F_on, as before, and the lightness taken back
    gradually over the band above d_on, so the damping does not snap back at walking pace.

    Args:
        wrench_obs: (3,) F_obs (fx, fy, τz) on the base (None: no obstacle force).
        clearance_m: the obstacle model's clearance [m] (None: not known).
        p: the variable-admittance parameters.
    """
    level = 0.0
    if clearance_m is not None:
        d_on, band = p.obstacle_clearance_m, p.obstacle_band_m
        if band > 0.0:
            level = min(1.0, max(0.0, (d_on + band - clearance_m) / band))
        elif clearance_m < d_on:
            level = 1.0
    if wrench_obs is not None:
        w = np.asarray(wrench_obs, dtype=np.float64)
        force = max(math.hypot(float(w[0]), float(w[1])), abs(float(w[2])) / 0.5)
        if p.obstacle_force_n > 0.0:
            level = max(level, min(1.0, force / p.obstacle_force_n))
        elif force > 0.0:
            level = 1.0
    return level


class VariableAdmittance:
    """The variable base damping law and its energy tank (see the module docstring).

    Call :meth:`step` in place of ``TwoMassAdmittance.step``: it runs the constant-gain step, then
    rescales the base rows by the scheduled damping and updates the tank.

    Args:
        params: the admittance parameters (``damping_base``, ``mass_base``, ``variable``).
    """

    def __init__(self, params: AdmittanceParams) -> None:
        self.set_params(params)
        self.reset()

    def set_params(self, params: AdmittanceParams) -> None:
        """Use new parameters (a runtime change); the intent level and the tank carry over."""
        p = params.variable
        self._p = p
        idx = list(BASE_AXES)
        self._d_th = np.asarray(params.damping_base, dtype=np.float64)[idx]
        self._m_th = np.asarray(params.mass_base, dtype=np.float64)[idx]
        self._active = self._d_th > 0.0  # an undamped axis has nothing to scale
        self._f_min = np.where(self._active, np.asarray(p.damping_min_fraction), 1.0)
        push_d = np.array([0.0, p.push_lateral_damping_nspm, p.push_yaw_damping_nmsprad])
        self._push_scale = np.where(
            self._active, push_d / np.where(self._active, self._d_th, 1.0), 1.0
        )

    def reset(self) -> None:
        """Thesis damping (λ = 1), the tank at its initial level, the power filter at zero."""
        self._lam = 1.0
        self._tank_j = self._p.tank_initial_j
        self._tank_min_seen_j = self._tank_j
        self._p_filt = 0.0
        self._p_rate = 0.0
        self.last_balance = TankStep(0.0, 0.0, 0.0, 0.0)
        self._rail: FloatArray | None = None
        self._last_scale = np.ones(3)
        self._window: deque[tuple[float, float]] = deque()  # (h, λ) of the last level_window_s
        self._applied = 1.0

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
        total = sum(step for step, _ in window)
        while len(window) > 1 and total - window[0][0] >= self._p.level_window_s - 1e-12:
            total -= window.popleft()[0]
        self._applied = sum(step * level for step, level in window) / sum(
            step for step, _ in window
        )
        return self._applied

    @property
    def tank_energy_j(self) -> float:
        """The tank's level [J]."""
        return self._tank_j

    @property
    def tank_min_j(self) -> float:
        """The lowest level the tank reached since the last :meth:`reset` [J]."""
        return self._tank_min_seen_j

    @property
    def damping_base(self) -> FloatArray:
        """(3,) the base damping on x, y, yaw of the last step [N·s/m, N·s/m, N·m·s/rad]."""
        return self._d_th * self._last_scale

    def _scale(self, lam: float) -> FloatArray:
        return self._f_min + lam * (1.0 - self._f_min)

    def schedule(
        self,
        wrench_ext: FloatArray,
        twist_base: FloatArray,
        h: float,
        wrench_obs: FloatArray | None = None,
        clearance_m: float | None = None,
    ) -> float:
        """Advance the intent level λ by one step of the law (rate-limited); return it.

        Args:
            wrench_ext: (≥2,) F_ext, its planar force (fx, fy) [N] is read.
            twist_base: (≥2,) the base velocity (vx, vy) at the start of the step [m/s].
            h: step [s].
            wrench_obs: (3,) F_obs (fx, fy, τz) on the base; the level is held at or above
                :func:`obstacle_level` (None: no obstacle force).
            clearance_m: the obstacle model's clearance [m]; likewise (None: not known).
        """
        p = self._p
        fx, fy = float(wrench_ext[0]), float(wrench_ext[1])
        wx, wy = float(twist_base[0]), float(twist_base[1])
        power = fx * wx + fy * wy
        alpha = -math.expm1(-2.0 * math.pi * p.power_filter_hz * h)
        filtered = self._p_filt + alpha * (power - self._p_filt)
        # the rate of P̃, itself low-passed (the same cutoff): the raw difference quotient of a
        # first-order filter passes the control rate's Nyquist ripple with a gain of ≈ 12/s, which
        # fed the fall drive and the base back into a two-step limit cycle of the partner's force
        self._p_rate += alpha * ((filtered - self._p_filt) / h - self._p_rate)
        self._p_filt = filtered
        speed = math.hypot(wx, wy)
        along = power / speed if speed > 0.0 else 0.0
        lam_prev = self._lam
        if speed < p.min_speed_mps or along <= -p.release_force_n:
            lam = min(1.0, lam_prev + h / p.rise_time_s)
        else:
            lam = max(0.0, lam_prev - fall_drive(along, self._p_rate, p) * h / p.fall_time_s)
        # near obstacles the level is held at or above the obstacle level, approached at the rise rate
        lam_obs = obstacle_level(wrench_obs, clearance_m, p)
        self._lam = max(lam, min(lam_obs, lam_prev + h / p.rise_time_s))
        return self._lam

    @property
    def on_rail(self) -> bool:
        """Whether the push rail is engaged."""
        return self._rail is not None

    def rail_wrench(
        self, wrench_ext: FloatArray, twist_base: FloatArray, pose_odom: FloatArray
    ) -> FloatArray:
        """Engage or release the push rail and return its wrench (fx, fy, τz) on the base, base axes.

        Args:
            wrench_ext: (≥1,) F_ext; its x (base axes) is the push when negative [N].
            twist_base: (≥1,) the virtual base velocity at the start of the step [m/s].
            pose_odom: (3,) the base pose (x, y, yaw) in odom [m, rad].
        """
        p = self._p
        push = -float(wrench_ext[0])
        backing = float(twist_base[0]) < -p.min_speed_mps
        if p.push_lateral_stiffness_npm <= 0.0 and p.push_yaw_stiffness_nmprad <= 0.0:
            return np.zeros(3)
        if self._rail is None and push > p.push_engage_force_n and backing:
            self._rail = np.asarray(pose_odom, dtype=np.float64).copy()
        elif self._rail is not None and (push < p.push_release_force_n or twist_base[0] > 0.0):
            self._rail = None
        if self._rail is None:
            return np.zeros(3)
        xr, yr, yaw_r = (float(v) for v in self._rail)
        x, y, yaw = (float(v) for v in pose_odom)
        cr, sr = math.cos(yaw_r), math.sin(yaw_r)
        lateral = -sr * (x - xr) + cr * (y - yr)  # [m] offset from the rail line
        f = -p.push_lateral_stiffness_npm * lateral  # [N] along the rail's left normal
        fx_o, fy_o = -sr * f, cr * f
        c, s = math.cos(yaw), math.sin(yaw)
        heading = math.remainder(yaw - yaw_r, 2.0 * math.pi)
        return np.array(
            [c * fx_o + s * fy_o, -s * fx_o + c * fy_o, -p.push_yaw_stiffness_nmprad * heading]
        )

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
        """One admittance step with the scheduled base damping (arguments as ``admittance.step``).

        Args:
            pose_odom: (3,) the base pose in odom; None: no push rail.
            twist_measured: (≥2,) the measured base twist (odometry, base_link) the law reads;
                None: the virtual base twist.
            clearance_m: the obstacle model's clearance [m] (None: not known).

        Returns:
            The admittance's result with ``twist_base_des`` from the variable base rows; the
            admittance's base state is set to it.
        """
        w0 = admittance.state.twist_base[list(BASE_AXES)]
        f_ext = np.asarray(wrench_ext, dtype=np.float64)
        f_obs = np.asarray(wrench_obs, dtype=np.float64)
        if pose_odom is not None:
            f_obs = f_obs + self.rail_wrench(f_ext, w0, np.asarray(pose_odom, dtype=np.float64))
        res = admittance.step(f_ext, f_obs, dt_s)
        h = res.dt_s
        act = self._active
        phi = np.where(act, np.exp(-h * self._d_th / np.where(act, self._m_th, 1.0)), 1.0)
        drive_step = res.twist_base_des - phi * w0  # X: what the drive added (thesis gains)
        u = np.where(act, self._d_th * drive_step / np.where(act, 1.0 - phi, 1.0), 0.0)
        v_law = w0 if twist_measured is None else np.asarray(twist_measured, dtype=np.float64)
        lam = self.schedule(f_ext, v_law, h, np.asarray(wrench_obs, dtype=np.float64), clearance_m)
        s = self._scale(self.smooth(lam, h))
        if (
            self._rail is not None
        ):  # raised y and yaw damping on the rail (s > 1 only fills the tank)
            s = np.where(act, np.maximum(s, self._push_scale), s)
        balance = self._balance(w0, u, s, h)
        if self._tank_j - balance.injection_j + balance.harvest_j < self._p.tank_min_j and np.any(
            s < 1.0
        ):
            # the tank cannot pay for this step: thesis damping at once (the safe direction)
            self._lam = self._applied = 1.0
            self._window.clear()
            self._window.append((h, 1.0))
            s = np.ones(3)
            balance = self._balance(w0, u, s, h)
        self._tank_j = min(
            self._p.tank_max_j, self._tank_j + balance.harvest_j - balance.injection_j
        )
        self._tank_min_seen_j = min(self._tank_min_seen_j, self._tank_j)
        self._last_scale = s
        # at s = 1 the constant-gain step itself, to the bit (no rounding of φ w + X)
        w1 = np.where(act & (s != 1.0), phi * w0 + drive_step / s, res.twist_base_des)
        after = admittance.state
        after.twist_base[list(BASE_AXES)] = w1
        admittance.set_state(after)
        self.last_balance = balance
        return dataclasses.replace(res, twist_base_des=w1)

    def _balance(self, w0: FloatArray, u: FloatArray, s: FloatArray, h: float) -> TankStep:
        act = self._active
        if not np.any(act):
            return TankStep(0.0, 0.0, 0.0, 0.0)
        w0a, ua, sa, m, d = w0[act], u[act], s[act], self._m_th[act], self._d_th[act]
        w1, int_w, int_w2 = step_integrals(w0a, ua, sa, m, d, h)
        return TankStep(
            port_j=float(np.sum(ua * int_w)),
            harvest_j=float(self._p.harvest_fraction * np.sum(d * int_w2)),
            injection_j=float(np.sum((1.0 / sa - 1.0) * ua * int_w)),
            kinetic_j=float(np.sum(0.5 * m * (w1 * w1 - w0a * w0a))),
        )
