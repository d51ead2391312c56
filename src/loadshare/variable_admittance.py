"""Variable base admittance with an energy tank (issue 14): light to carry at a walking pace.

The thesis' base damping (6.10) makes the partner pull ``F = D_base v``: 20 N at 1 m/s. This module
lowers the base damping on x, y and yaw while the partner pulls along the motion and restores it
when they brake or reverse (Duchaine & Gosselin 2007; Lecours, St-Onge & Gosselin 2012), with an
energy tank that keeps the variable part passive (Ferraguti et al. 2013, 2019).

**The law.** Per base axis ``i`` ∈ (x, y, yaw) the damping is

    D_i(t) = D_min,i + λ(t) (D_th,i − D_min,i),     D_min,i = f_i D_th,i,   λ ∈ [0, 1]

(``D_th`` = ``admittance.damping_base``, ``f`` = ``variable.damping_min_fraction``), so D_i stays in
[D_min,i, D_th,i]. One intent level λ serves all three axes (scaling x and y alike keeps the
direction the base takes from the pull). With F the planar human force (F_ext, control frame), v
the measured planar base velocity (odometry: what the partner feels; a base the safety layer
holds back does not count as moving), u = F·v/|v| the pull along the motion and P̃ the
first-order low-pass (``power_filter_hz``) of the power P = F·v, per step h:

    λ* = λ + h / T_rise              if |v| < v_min or u ≤ −F_release  (the partner holds back
                                     or reverses)
    λ* = λ − g h / T_fall            otherwise,
         g = clip(2u/F_engage − 1, 0, 1) · clip(2 + (dP̃/dt)/Ṗ_tol, 0, 1)
    λ ← max(λ*, min(λ_obs, λ + h / T_rise)),
         λ_obs = max(clip((d_on + b − d)/b, 0, 1), clip(|F_obs|/F_on, 0, 1))

clipped to [0, 1]. The fall runs at full rate while the partner pulls along the motion with at
least F_engage and F·v is not falling faster than Ṗ_tol, and not at all below half that pull or
with F·v falling at twice that rate; g is continuous in between. (An earlier on/off version of
that rule chattered: the fall itself lowers F·v, which stopped the fall, which let F·v recover,
alternating at the control rate; the base's speed and the partner's force carried that ripple,
the "high-frequency force index" of issue 14.) A pull across the motion (a turn: u small) holds
the damping; a pull against it (the partner slows, stops or reverses: the hand spring is
compressed) restores it. The damping falls at most ``(D_th − D_min)/T_fall`` per second and
returns at most ``(D_th − D_min)/T_rise`` per second (``fall_time_s`` 1.5 s, ``rise_time_s``
0.15 s).

**Near obstacles** the level is held at or above λ_obs (approached at most at the rise rate), with
d the field model's clearance, d_on = ``obstacle_clearance_m``, b = ``obstacle_band_m``, |F_obs|
the planar obstacle force or |τ_obs| over a 0.5 m lever and F_on = ``obstacle_force_n``: the
thesis damping below d_on or above F_on (in a symmetric corridor the walls' forces cancel, their
nearness does not), and over the band above d_on the lightness is taken back in proportion. A
light base (and above all a light sideways row, D_y at a quarter) in a 1.1 m corridor lets the
field model's lateral forces swing it (lateral oscillation RMS 0.078 m/s in ``passage_110``
against 0.0013 m/s with the constant gains, measured), so the lightness is for free floor. The
band is there because a step at d_on, taken at the rise rate while walking into the corridor at
0.6 m/s, quadrupled the damping in 0.15 s: the base lost a third of its speed at once and the
hand force jolted (session 5 put 91 % of ``pace_passage``'s force power above 2 Hz, seed 0,
there, with a metric that also charged a run for the seam between its ends, fixed in session 8:
the jolt was real, the share not remeasured); over b = 0.3 m at that pace the return takes 0.5 s.

**The applied level.** The damping follows λ averaged over the last ``level_window_s`` (50 ms,
time-weighted): a moving average keeps the bounds and both rate limits, reaches a constant level
exactly (at λ = 1 the thesis step to the bit), and takes out the staircase the field model's
clearance, updated at the 40 Hz scan rate, puts on λ_obs near walls (a 2.5-step zig-zag of the
damping and of the partner's force). A fall is followed over the longer ``fall_window_s``
(0.6 s): the applied level is the larger of the two means, so a rise (the safe direction) comes
as fast as before while the fall's corners are rounded; the fall's end at the floor was a kink
at the full fall rate, and 1/s, what the base answers per newton, changes fastest there (16× the
rate at s = 1 for f = 0.25): the partner's speed and force rang at 2–3 Hz after it
(``pace_straight``, 1.5–4.5 s). The rate dP̃/dt is itself low-passed at ``power_filter_hz``:
taken raw, the ripple of P at the control rate reached the fall drive with a gain of about 12/s and
closed a two-step limit cycle through the base (±0.15 N on the partner's force while the damping
fell, ``pace_straight``).

**The mass scales with the damping** (the law at every frequency, ``light_band_time_s`` 0; the
light band below replaces this on the axes where τ > 0): M_i(t) = s_i M_th,i with
s_i = D_i/D_th,i, so the base's time constant M/D is held at the thesis value (5 ms on x, 10 ms
on y, 25 ms on yaw; the "stated range" of the issue is this single point). Then (6.3) on a base
axis,

    s M_th ẇ = −s D_th w + u_b,   u_b = K e + D v + F_obs   (the drive of the base row)

is the thesis row driven by u_b / s. Because the base state w feeds back into neither e nor v
(the one-way coupling of :mod:`loadshare.admittance`), the exact ZOH step of the variable row
follows from the constant-gain step: with φ = exp(−h D_th/M_th) and X = w'_th − φ w (what the drive
added over the step under the thesis gains),

    w' = φ w + X / s.                                          (exact for s held over the step)

The same X defines the step's equivalent held drive ū_b = D_th X / (1 − φ).

**The light band** (issue 14, the force above 2 Hz). The law above lowers the damping at every
frequency, and the base rows are damping-dominated up to D/M = 40–200 rad/s, so the base answers
the force sensor's noise 1/s times more (4× on x and y): the partner's hand turned that into
force above 2 Hz (``hf_force_rms_n`` 1.2× the constant gains' on ``pace_straight``). With
``light_band_time_s`` τ > 0 on an axis the lightness is a low-band actuator on the thesis row
instead:

    M_th ẇ = −D_th w + u_b + f̃,   τ df̃/dt = (1/s − 1) u_b − f̃      (s < 1)

(stepped exactly for the held input: f̃ ← f̃ + α ((1/s − 1) u_b − f̃), α = 1 − exp(−h/τ), f̃ then
held over the step). Below the cutoff 1/(2π τ) the base has the damping s D_th as before; above
it the thesis response, (1 + (1/s − 1)/(1 + jωτ))/(M_th jω + D_th). The mass is no longer
scaled: the base's time constant is the thesis M_th/D_th (5, 10, 25 ms) at high frequency, and
the lightness itself arrives with τ (defaults 0.12 s on x, 0.32 s on y and yaw: 1.3, 0.5, 0.5 Hz).
A scale s > 1 (the push rail) acts at once, as before (the row s M ẇ = −s D w + u_b: its
stability analysis below is quasi-static), and f̃'s input is 0 there (what it holds decays with
τ). τ = 0 on every axis is the law above, step for step.

**The tank** (passivity guard). Write the variable row as the thesis row plus a virtual actuator,
M_th ẇ = −D_th w + u_b + f_a with f_a = (1/s − 1) u_b, whose power is P_a = f_a w. The tank T
stores a share σ (``harvest_fraction``) of the thesis damper's dissipation and pays for P_a:

    Ṫ = σ D_th w² − (1/s − 1) u_b w.

Then d/dt(½ M_th w² + T) = u_b w − (1 − σ) D_th w² ≤ u_b w: with T ≥ 0, the energy the base can
ever give back through its drive port is at most its initial store ½ M_th w(0)² + T(0). Per step
the integrals ∫w dt and ∫w² dt are computed in closed form for the held drive (w relaxes
exponentially to w∞ = ū_b/(s D_th)), so the discrete balance is exact. The balance holds for any
actuator the tank pays for: with the light band, f_a = f̃ (plus the rail's (1/s − 1) u_b), the
tank pays Ṫ = σ D_th w² − f_a w, and the step's integrals are the thesis row's (s = 1) under the
held drive u_b + f_a. The damping may only be below the thesis value while the tank holds
energy: a step whose injection would take T below ``tank_min_j`` is taken with s = 1 (all three
axes back at D_th, λ = 1), where P_a = 0 and the tank only fills (with the light band: f̃ = 0
for that step and the filter's state set to 0, so the refused actuator is not offered again at
the next step; λ restarts at 1, where f̃'s input is 0, so it grows again from 0 without a jump;
the refused step itself drops f̃ at once, as the law without the band drops s to 1). The tank is
capped at ``tank_max_j`` (the rest is dissipated). Its level is recorded (``tank_energy_j``) and
its minimum is a run metric.

**The push rail** (yaw stability under a push). When the partner walks back toward the robot and
pushes the board (F_ext,x < −``push_engage_force_n`` in base axes while the virtual base backs
up, w_x < −v_min: F·v > 0 with the motion backward), the thesis admittance is unstable in yaw and
sideways, like a trailer pushed through its hitch: the partner's hand only transmits a force
along the line from their body to the board end (a pivot ℓ ≈ ``reach_m`` = 0.35 m from it), so a
yaw θ or a lateral offset y_b of the base tilts the push and the tilted push turns the base
further. Quasi-statically (the base rows settle in 5–25 ms), with the push P [N], the grasp 1 m
ahead of the base and the board L = 0.914 m, the board end sits at y_E = y_b + a θ (a = 1 + L)
and the human force has the lateral part P y_E/ℓ; with b = a/ℓ + 1:

    D_rz θ̇ = L P (y_E/ℓ + θ) − k_ψ θ
    D_y ẏ_b = P (y_E/ℓ + θ) − k_lat y_b − (D_y/D_x) P θ

Without springs (k = 0) the yaw row alone has the positive rate L P b / D_rz (≈ 20 s⁻¹ at
P = 14 N with the thesis' D_rz = 4): the jackknife. The rail holds the base on the line it was
on when the push began: a lateral spring k_lat to that line and a yaw spring k_ψ to that
heading, added to the base drive, with the y and yaw damping raised to ``push_*_damping`` so the
spring loops stay slow (k/D ≈ 2–3 s⁻¹, well inside what the Ridgeback's 1 rad/s² follows). The
2×2 system above (state y_b, θ) is stable when its trace is negative and its determinant positive:

    (P/ℓ − k_lat)/D_y + (L P b − k_ψ)/D_rz < 0,
    (k_lat − P/ℓ)(k_ψ − L P b) + L P² (D_y/D_x − b)/ℓ > 0.

With the defaults (k_lat = k_ψ = 300, D_y = 150, D_rz = 100, D_x between 5 and 20, ℓ = 0.35 m,
b ≈ 6.5) the trace binds: stable for every push below ≈ 64 N (the determinant stays positive,
D_y/D_x ≥ 7.5 > b). The EE's own yaw compliance is the tighter bound: the push's tilt about the
grasp acts as a negative rotational stiffness L P (L/ℓ + 1) against K_rz = 100 N·m/rad, so the
grasp stays stiff for pushes below ≈ 30 N (the measured pushes in ``stop_and_go`` peak at 13 N).
The springs
are conservative and start relaxed (reference = the pose at engagement), the rail releases when
the push falls below ``push_release_force_n`` or the base stops backing up, so it stays passive;
the raised damping (s > 1) only fills the tank when the drive works along the motion. While on
the rail the partner cannot steer the robot sideways (a pivot cannot): that is the price.

**Default per model**: ``variable.enabled: null`` resolves to on with ``obstacle.model: field`` and
off with ``thesis`` (:func:`variable_enabled`); the thesis reproductions pin the thesis model and
so keep the constant gains. ``admittance.variable.enabled: true/false`` forces it either way.

**Compiled** (issue 16): after the constant-gain step, :meth:`VariableAdmittance.step` is one
compiled call (``_variable_admittance_kernels.law_step``: the schedule, the level's window kept as
a ring of (h, λ) rows, the scaled base step and the tank), equal to the bit to the Python it
replaced (``tests/reference/variable_admittance_glue.py``): 29.5 → 19.5 µs a step, warm. Its sums
run left to right, as Python 3.11's ``sum`` does (3.12's compensated ``sum`` would round the
Python reference, not this code, differently).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare import _variable_admittance_kernels as kernels
from loadshare._variable_admittance_kernels import (
    axis_integrals,
    fall_drive_kernel,
    law_step,
    obstacle_level_kernel,
    resum_kernel,
    schedule_kernel,
    smooth_kernel,
    variable_step,
)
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
    rows = [
        axis_integrals(w0_i, u_i, s_i, m_i, d_i, h)
        for w0_i, u_i, s_i, m_i, d_i in zip(
            *(np.asarray(a, dtype=np.float64).tolist() for a in (w0, u, s, mass, damping)),
            strict=True,
        )
    ]
    w1, int_w, int_w2 = (np.array([r[k] for r in rows]) for k in range(3))
    return w1, int_w, int_w2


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
    return fall_drive_kernel(float(along_n), float(power_rate_wps), float(p.engage_force_n),
                             float(p.power_rate_tolerance_wps))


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
    has_obs = wrench_obs is not None
    fx = fy = tz = 0.0
    if wrench_obs is not None:
        w = np.asarray(wrench_obs, dtype=np.float64)
        fx, fy, tz = float(w[0]), float(w[1]), float(w[2])
    return obstacle_level_kernel(
        has_obs, fx, fy, tz, clearance_m is not None,
        0.0 if clearance_m is None else float(clearance_m), float(p.obstacle_clearance_m),
        float(p.obstacle_band_m), float(p.obstacle_force_n))


_NO_RAIL = np.zeros(3)  # (read only)


class VariableAdmittance:
    """The variable base damping law and its energy tank (see the module docstring).

    Call :meth:`step` in place of ``TwoMassAdmittance.step``: it runs the constant-gain step, then
    rescales the base rows by the scheduled damping and updates the tank.

    Args:
        params: the admittance parameters (``damping_base``, ``mass_base``, ``variable``).
    """

    def __init__(self, params: AdmittanceParams) -> None:
        self._p = params.variable  # (reset reads the tank's initial level)
        self.reset()
        self.set_params(params)

    def set_params(self, params: AdmittanceParams) -> None:
        """Use new parameters (a runtime change); the intent level and the tank carry over."""
        p = params.variable
        self._p = p
        self._law = np.array([
            p.power_filter_hz, p.min_speed_mps, p.release_force_n, p.rise_time_s, p.fall_time_s,
            p.engage_force_n, p.power_rate_tolerance_wps, p.obstacle_clearance_m,
            p.obstacle_band_m, p.obstacle_force_n, p.level_window_s, p.fall_window_s,
            p.tank_max_j, p.tank_min_j, p.harvest_fraction], dtype=np.float64)
        assert self._law.size == kernels.LAW_SIZE
        self._resum()  # the long window's sums afresh (kept only while fall_window_s is on)
        self._tau = np.asarray(p.light_band_time_s, dtype=np.float64)
        self._band_on = bool(np.any(self._tau > 0.0))
        idx = list(BASE_AXES)
        self._d_th = np.asarray(params.damping_base, dtype=np.float64)[idx]
        self._m_th = np.asarray(params.mass_base, dtype=np.float64)[idx]
        self._active = self._d_th > 0.0  # an undamped axis has nothing to scale
        self._f_min = np.where(self._active, np.asarray(p.damping_min_fraction), 1.0)
        push_d = np.array([0.0, p.push_lateral_damping_nspm, p.push_yaw_damping_nmsprad])
        self._push_scale = np.where(
            self._active, push_d / np.where(self._active, self._d_th, 1.0), 1.0
        )
        # the per-axis constants as variable_step reads them (kernels.A_* rows)
        self._axes = np.ascontiguousarray(np.stack([
            self._active.astype(np.float64), self._d_th, self._m_th, self._f_min,
            self._push_scale, self._tau]))

    def reset(self) -> None:
        """Thesis damping (λ = 1), the tank at its initial level, the power filter at zero."""
        # the law's state (_variable_admittance_kernels.S_*): P̃ and its rate, λ, the applied
        # level, the tank and its lowest level, the long window's Σh, Σhλ and steps since they
        # were summed afresh, and the window's ring (head, count) of (h, λ) rows
        self._state = np.zeros(kernels.STATE_SIZE)
        self._state[kernels.S_LAM] = self._state[kernels.S_APPLIED] = 1.0
        self._state[kernels.S_TANK] = self._state[kernels.S_TANK_MIN_SEEN] = self._p.tank_initial_j
        self._window = np.zeros((64, 2))  # grown by _room() when full
        self._balance = (0.0, 0.0, 0.0, 0.0)  # (port, harvest, injection, kinetic) [J]
        self._rail: FloatArray | None = None
        self._last_scale = np.ones(3)
        self._band = np.zeros(3)  # f̃ per base axis: the light band's filter state

    @property
    def last_balance(self) -> TankStep:
        """The energy balance of the last step (zeros before the first)."""
        return TankStep(*self._balance)

    def _room(self) -> None:
        """At least one free row in the window's ring (the oldest row first after a growth)."""
        cap = self._window.shape[0]
        if self._state[kernels.S_COUNT] < cap:  # (the count is a whole number)
            return
        head, count = int(self._state[kernels.S_HEAD]), int(self._state[kernels.S_COUNT])
        order = (head + np.arange(count)) % cap
        self._window = np.concatenate([self._window[order], np.zeros((cap, 2))])
        self._state[kernels.S_HEAD] = 0.0

    @property
    def intent_level(self) -> float:
        """λ ∈ [0, 1]: 1 is the thesis damping, 0 the floor."""
        return float(self._state[kernels.S_LAM])

    @property
    def applied_level(self) -> float:
        """The level the damping of the last step used: λ averaged over ``level_window_s``."""
        return float(self._state[kernels.S_APPLIED])

    def smooth(self, lam: float, h: float) -> float:
        """Add λ of a step of length ``h`` to the window and return the window's time-weighted mean.

        A moving average of a rate-limited level keeps its bounds and its rate limits, reaches a
        constant level exactly (the thesis step to the bit at λ = 1) and removes the ripple a
        clearance updated only at the scan rate (40 Hz) would put on λ_obs near walls. A fall is
        followed over the longer window ``fall_window_s`` (its corners rounded), a rise over the
        short one (the newest entries): the larger of the two means. The long window holds 300
        steps at 500 Hz, so its sums run along (summed afresh every 4096 steps and on a change).
        (Compiled: ``_variable_admittance_kernels.smooth_kernel``.)
        """
        self._room()
        return smooth_kernel(self._state, self._window, self._law, float(lam), float(h))

    def _resum(self) -> None:
        """The long window's running sums (Σh, Σhλ, steps since) summed afresh from the window."""
        resum_kernel(self._state, self._window)

    @property
    def light_actuator(self) -> FloatArray:
        """(3,) f̃, the low-band actuator the last step applied on x, y, yaw [N, N, N·m] (zeros
        when ``light_band_time_s`` is 0 on every axis: the lightness is then at every frequency)."""
        return self._band.copy()

    @property
    def tank_energy_j(self) -> float:
        """The tank's level [J]."""
        return float(self._state[kernels.S_TANK])

    @property
    def tank_min_j(self) -> float:
        """The lowest level the tank reached since the last :meth:`reset` [J]."""
        return float(self._state[kernels.S_TANK_MIN_SEEN])

    @property
    def damping_base(self) -> FloatArray:
        """(3,) the base damping on x, y, yaw of the last step [N·s/m, N·s/m, N·m·s/rad]."""
        return self._d_th * self._last_scale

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

        (Compiled: ``_variable_admittance_kernels.schedule_kernel``.)
        """
        ox = oy = oz = 0.0
        if wrench_obs is not None:
            ox, oy, oz = (float(v) for v in np.asarray(wrench_obs, dtype=np.float64)[:3])
        return schedule_kernel(
            self._state, self._law, float(wrench_ext[0]), float(wrench_ext[1]),
            float(twist_base[0]), float(twist_base[1]), float(h), wrench_obs is not None,
            ox, oy, oz, clearance_m is not None,
            0.0 if clearance_m is None else float(clearance_m))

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
        f_ext = np.asarray(wrench_ext, dtype=np.float64)
        obs = np.asarray(wrench_obs, dtype=np.float64)  # (the law reads F_obs without the rail)
        v_meas = None if twist_measured is None else np.asarray(twist_measured, dtype=np.float64)
        pose = None if pose_odom is None else np.asarray(pose_odom, dtype=np.float64)
        # (a finite pose and F_ext make a finite rail wrench: the compiled call's F_obs is checked)
        if (f_ext.shape == (6,) and obs.shape == (3,) and math.isfinite(dt_s)
                and math.isfinite(sum(f_ext.tolist()) + sum(obs.tolist()))
                and (pose is None or (pose.shape == (3,) and math.isfinite(sum(pose.tolist()))))
                and (v_meas is None or (v_meas.ndim == 1 and v_meas.shape[0] >= 2))):
            return self._step_compiled(admittance, f_ext, obs, dt_s, pose, v_meas, clearance_m)
        return self._step_in_python(admittance, f_ext, obs, dt_s, pose_odom, v_meas, clearance_m)

    def _step_in_python(self, admittance: TwoMassAdmittance, f_ext: FloatArray, obs: FloatArray,
                        dt_s: float, pose_odom: ArrayLike | None, v_meas: FloatArray | None,
                        clearance_m: float | None) -> AdmittanceResult:
        """:meth:`step` call by call: the path of inputs that are not finite or not shaped (the
        admittance's checks raise on them) and what :meth:`_step_compiled` equals."""
        w0 = admittance.base_twist()  # (vx, vy, wz) of the virtual base before the step
        f_obs = obs
        if pose_odom is not None:
            f_obs = f_obs + self.rail_wrench(f_ext, w0, np.asarray(pose_odom, dtype=np.float64))
        res = admittance.step(f_ext, f_obs, dt_s)
        h = res.dt_s
        v_law = w0 if v_meas is None else v_meas
        ox, oy, oz = obs[:3].tolist()
        # one compiled call: the level (schedule, then the window's mean), the scaled base step on
        # the three axes (φ = exp(−h D/M), the drive's held input, the scale, the low band, the
        # tank's balance or the thesis step when the tank cannot pay) and the tank's new level
        self._room()
        w1, s, port, harvest, injection, kinetic, _, self._band = law_step(
            self._state, self._window, self._law, float(f_ext[0]), float(f_ext[1]),
            float(v_law[0]), float(v_law[1]), h, True, ox, oy, oz, clearance_m is not None,
            0.0 if clearance_m is None else float(clearance_m), w0, res.twist_base_des,
            self._active, self._d_th, self._m_th, self._f_min, self._push_scale,
            self._rail is not None, self._band_on, self._tau, self._band)
        self._last_scale = s
        admittance.set_base_twist(w1)
        self._balance = (port, harvest, injection, kinetic)
        res.twist_base_des = w1
        return res

    def _step_compiled(self, admittance: TwoMassAdmittance, f_ext: FloatArray, obs: FloatArray,
                       dt_s: float, pose_odom: ArrayLike | None, v_meas: FloatArray | None,
                       clearance_m: float | None) -> AdmittanceResult:
        """:meth:`step` with a finite (6,) F_ext, (3,) F_obs, ``dt_s`` and pose: the rail in
        Python, then the constant-gain step, the law and the base twist in one compiled call
        (:func:`~loadshare._variable_admittance_kernels.variable_step`), the same floats."""
        s0 = admittance.state_vector
        rail = _NO_RAIL
        if pose_odom is not None:  # (the rail reads the virtual base twist before the step)
            rail = self.rail_wrench(f_ext, s0[12:], np.asarray(pose_odom, dtype=np.float64))
        phi, gamma, h, clamped, computed = admittance.discretised(dt_s)
        self._room()
        vx = vy = 0.0
        if v_meas is not None:
            vx, vy = float(v_meas[0]), float(v_meas[1])
        s1, w1, s, port, harvest, injection, kinetic, self._band, ok = variable_step(
            phi, gamma, s0, f_ext, obs, rail, pose_odom is not None, self._state, self._window,
            self._law, v_meas is not None, vx, vy, h, clearance_m is not None,
            0.0 if clearance_m is None else float(clearance_m), self._axes,
            self._rail is not None, self._band_on, self._band)
        self._last_scale = s
        admittance.replace_state_vector(s1)
        if not ok:  # a non-finite state: the admittance's own check refuses it (and raises)
            admittance.set_base_twist(w1)
        self._balance = (port, harvest, injection, kinetic)
        return AdmittanceResult(twist_base_des=w1, twist_ee_rel_des=s1[6:12].copy(),
                                x_error=s1[:6].copy(), dt_s=h, dt_clamped=clamped,
                                expm_computed=computed)
