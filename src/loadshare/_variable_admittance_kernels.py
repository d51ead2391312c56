"""Compiled (numba) kernels of :mod:`loadshare.variable_admittance`: the per-step arithmetic of the
scheduled base damping on its three axes, operation for operation the numpy law it replaced (kept in
``tests/reference/variable_admittance.py``), so the results are equal to the bit."""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._admittance_kernels import propagate
from loadshare._exact_math_kernels import hypot, py_max, py_min
from loadshare.arrays import FloatArray


@numba.njit(cache=True, nogil=True, error_model="numpy")
def axis_integrals(w0: float, u: float, s: float, mass: float, damping: float,
                   h: float) -> tuple[float, float, float]:  # pragma: no cover (compiled)
    """``(w1, ∫w dt, ∫w² dt)`` of ``s M ẇ = −s D w + u`` on one axis over ``h`` (u, s held)."""
    a = damping / mass
    phi = math.exp(-a * h)
    w_inf = u / (s * damping)
    delta = w0 - w_inf
    e1 = -math.expm1(-a * h) / a
    e2 = -math.expm1(-2.0 * a * h) / (2.0 * a)
    int_w = w_inf * h + delta * e1
    int_w2 = w_inf * w_inf * h + 2.0 * w_inf * delta * e1 + delta * delta * e2
    return w_inf + delta * phi, int_w, int_w2


@numba.njit(cache=True, nogil=True, error_model="numpy")
def tank_balance(w0: FloatArray, u: FloatArray, s: FloatArray, active: np.ndarray,
                 mass: FloatArray, damping: FloatArray, h: float
                 ) -> tuple[float, float, float, float]:  # pragma: no cover (compiled)
    """(port, Σ D ∫w² dt, injection, kinetic) [J] over the damped axes, summed in axis order
    (numpy's sum of up to three terms: (t0 + t1) + t2)."""
    port = 0.0
    harvest = 0.0
    injection = 0.0
    kinetic = 0.0
    first = True
    for i in range(w0.size):
        if not active[i]:
            continue
        w1, int_w, int_w2 = axis_integrals(w0[i], u[i], s[i], mass[i], damping[i], h)
        t_port = u[i] * int_w
        t_harvest = damping[i] * int_w2
        t_injection = (1.0 / s[i] - 1.0) * u[i] * int_w
        t_kinetic = 0.5 * mass[i] * (w1 * w1 - w0[i] * w0[i])
        if first:
            port, harvest, injection, kinetic = t_port, t_harvest, t_injection, t_kinetic
            first = False
        else:
            port += t_port
            harvest += t_harvest
            injection += t_injection
            kinetic += t_kinetic
    return port, harvest, injection, kinetic


@numba.njit(cache=True, nogil=True, error_model="numpy")
def variable_base_step(w0: FloatArray, thesis: FloatArray, h: float, active: np.ndarray,
                       damping: FloatArray, mass: FloatArray, f_min: FloatArray,
                       push_scale: FloatArray, level: float, on_rail: bool, tank_j: float,
                       tank_min_j: float, harvest_fraction: float
                       ) -> tuple[FloatArray, FloatArray, float, float, float, float,
                                  bool]:  # pragma: no cover (compiled)
    """One step of ``VariableAdmittance.step`` after the constant-gain step and the level.

    Args:
        w0: (3,) the base twist before the step; thesis: (3,) after the constant-gain step.
        h: the step [s]; active: (3,) the damped axes; damping, mass: (3,) the thesis gains.
        f_min: (3,) the damping floor's fraction; push_scale: (3,) the rail's (``on_rail``).
        level: the applied intent level; tank_j, tank_min_j: the tank now and its floor [J].

    Returns:
        (w1 (3,), s (3,), port, harvest, injection, kinetic [J], refused): ``refused`` when the tank
        could not pay for the scaled step, which is then the thesis step (s = 1).
    """
    n = w0.size
    phi = np.empty(n)
    drive = np.empty(n)
    u = np.empty(n)
    s = np.empty(n)
    for i in range(n):
        phi[i] = math.exp(-h * damping[i] / mass[i]) if active[i] else 1.0
        drive[i] = thesis[i] - phi[i] * w0[i]  # what the drive added (thesis gains)
        u[i] = damping[i] * drive[i] / (1.0 - phi[i]) if active[i] else 0.0  # its held input
        s[i] = f_min[i] + level * (1.0 - f_min[i])
        if on_rail and active[i]:  # raised y and yaw damping on the rail
            s[i] = max(s[i], push_scale[i])
    port, harvest, injection, kinetic = tank_balance(w0, u, s, active, mass, damping, h)
    harvest = harvest_fraction * harvest
    refused = False
    if tank_j - injection + harvest < tank_min_j:
        for i in range(n):
            refused = refused or s[i] < 1.0
    if refused:  # the tank cannot pay for this step: thesis damping at once (the safe direction)
        for i in range(n):
            s[i] = 1.0
        port, harvest, injection, kinetic = tank_balance(w0, u, s, active, mass, damping, h)
        harvest = harvest_fraction * harvest
    w1 = np.empty(n)
    for i in range(n):
        # at s = 1 the constant-gain step itself, to the bit (no rounding of φ w + X)
        w1[i] = phi[i] * w0[i] + drive[i] / s[i] if active[i] and s[i] != 1.0 else thesis[i]
    return w1, s, port, harvest, injection, kinetic, refused


@numba.njit(cache=True, nogil=True, error_model="numpy")
def variable_base_step_band(w0: FloatArray, thesis: FloatArray, h: float, active: np.ndarray,
                            damping: FloatArray, mass: FloatArray, f_min: FloatArray,
                            push_scale: FloatArray, level: float, on_rail: bool, tank_j: float,
                            tank_min_j: float, harvest_fraction: float, tau: FloatArray,
                            band: FloatArray
                            ) -> tuple[FloatArray, FloatArray, float, float, float, float, bool,
                                       FloatArray]:  # pragma: no cover (compiled)
    """One step of ``VariableAdmittance.step`` with the lightness in a low band (light_band_time_s).

    The base row is the thesis row (M_th, D_th) plus a virtual actuator. A scale s < 1 (the
    lightness) acts through the low-passed actuator only,

        M_th ẇ = −D_th w + u_b + f̃,   f̃ ← f̃ + α ((1/s − 1) u_b − f̃),   α = 1 − exp(−h/τ),

    a scale s > 1 (the push rail) at once, as before: the row ``s M ẇ = −s D w + u_b``, i.e. the
    thesis row driven by u_b/s (its actuator (1/s − 1) u_b unfiltered; f̃'s input is then 0 and
    what it holds decays). f̃ and the drives are held over the step, so the step and the tank's
    integrals are the thesis row's (s = 1 in :func:`axis_integrals`) under the held drive; the tank
    pays ∫ (drive − u_b) w dt. When it cannot (while an axis is light, s < 1, or f̃ still acts),
    the step is the thesis step on all axes and f̃ is set to 0 (the refused actuator is not
    applied again at the next step; λ restarts at 1, where its input is 0, so f̃ grows from 0
    again without a jump).

    Args:
        as :func:`variable_base_step`, and tau: (3,) the filter's time constant τ per axis [s]
        (0: no filter, α = 1); band: (3,) f̃ before the step [N, N·m].

    Returns:
        (w1, s, port, harvest, injection, kinetic, refused, f̃ (3,) after the step: the low-band
        actuator the step applied) [m/s, -, J, J, J, J, -, N or N·m].
    """
    n = w0.size
    phi = np.empty(n)
    gain = np.empty(n)
    drive = np.empty(n)
    u = np.empty(n)
    s = np.empty(n)
    light = band.copy()
    held = np.empty(n)
    lightening = False
    for i in range(n):
        phi[i] = math.exp(-h * damping[i] / mass[i]) if active[i] else 1.0
        gain[i] = -math.expm1(-h * damping[i] / mass[i]) if active[i] else 0.0  # 1 − φ
        drive[i] = thesis[i] - phi[i] * w0[i]  # what the drive added (thesis gains)
        u[i] = damping[i] * drive[i] / gain[i] if active[i] else 0.0  # its held input
        s[i] = f_min[i] + level * (1.0 - f_min[i])
        if on_rail and active[i]:  # raised y and yaw damping on the rail
            s[i] = max(s[i], push_scale[i])
        held[i] = u[i]
        if not active[i]:
            light[i] = 0.0
            continue
        target = (1.0 / s[i] - 1.0) * u[i] if s[i] < 1.0 else 0.0
        alpha = -math.expm1(-h / tau[i]) if tau[i] > 0.0 else 1.0  # np.expm1's libm call
        light[i] = light[i] + alpha * (target - light[i])
        if s[i] < 1.0 or light[i] != 0.0:
            lightening = True
        held[i] = (u[i] / s[i] if s[i] > 1.0 else u[i]) + light[i]
    port, harvest, injection, kinetic = _band_balance(w0, u, held, active, mass, damping, h)
    harvest = harvest_fraction * harvest
    refused = lightening and tank_j - injection + harvest < tank_min_j
    if refused:  # the tank cannot pay for this step: the thesis step (the safe direction)
        for i in range(n):
            s[i] = 1.0
            light[i] = 0.0
            held[i] = u[i]
        port, harvest, injection, kinetic = _band_balance(w0, u, held, active, mass, damping, h)
        harvest = harvest_fraction * harvest
    w1 = np.empty(n)
    for i in range(n):
        if active[i] and s[i] > 1.0:  # the rail: at once, as before (plus what f̃ has left)
            w1[i] = phi[i] * w0[i] + drive[i] / s[i] + gain[i] * light[i] / damping[i]
        elif active[i] and light[i] != 0.0:
            w1[i] = thesis[i] + gain[i] * light[i] / damping[i]
        else:  # no actuator: the constant-gain step itself, to the bit
            w1[i] = thesis[i]
    return w1, s, port, harvest, injection, kinetic, refused, light


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _band_balance(w0: FloatArray, u: FloatArray, held: FloatArray, active: np.ndarray,
                  mass: FloatArray, damping: FloatArray, h: float
                  ) -> tuple[float, float, float, float]:  # pragma: no cover (compiled)
    """(port, Σ D ∫w² dt, injection, kinetic) [J] of the thesis rows under the held drives ``held``
    (the drive u plus the actuator): port ∫ u w, injection ∫ (held − u) w."""
    port = 0.0
    harvest = 0.0
    injection = 0.0
    kinetic = 0.0
    for i in range(w0.size):
        if not active[i]:
            continue
        w1, int_w, int_w2 = axis_integrals(w0[i], held[i], 1.0, mass[i], damping[i], h)
        port += u[i] * int_w
        harvest += damping[i] * int_w2
        injection += (held[i] - u[i]) * int_w
        kinetic += 0.5 * mass[i] * (w1 * w1 - w0[i] * w0[i])
    return port, harvest, injection, kinetic


# ------------------------------------------------------------------ the intent level and its window
# The law's state (VariableAdmittance._state) and parameters (VariableAdmittance._law), by index.
(S_P_FILT, S_P_RATE, S_LAM, S_APPLIED, S_TANK, S_TANK_MIN_SEEN, S_SUM_H, S_SUM_HL, S_SINCE,
 S_HEAD, S_COUNT) = range(11)
STATE_SIZE = 11
(L_POWER_HZ, L_MIN_SPEED, L_RELEASE, L_RISE, L_FALL, L_ENGAGE, L_RATE_TOL, L_OBS_CLEAR, L_OBS_BAND,
 L_OBS_FORCE, L_SHORT, L_LONG, L_TANK_MAX, L_TANK_MIN, L_HARVEST) = range(15)
LAW_SIZE = 15
_RESUM_STEPS = 4096  # the long window's running sums are summed afresh this often


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fall_drive_kernel(along_n: float, power_rate_wps: float, engage_force_n: float,
                      power_rate_tolerance_wps: float) -> float:  # pragma: no cover (compiled)
    """``variable_admittance.fall_drive``: g ∈ [0, 1], the share of the full fall rate."""
    if engage_force_n > 0:
        pull = py_min(1.0, py_max(0.0, 2.0 * along_n / engage_force_n - 1.0))
    else:
        pull = 1.0 if along_n > 0.0 else 0.0
    tol = power_rate_tolerance_wps
    no_fall = 1.0 if power_rate_wps >= 0 else 0.0
    easing = py_min(1.0, py_max(0.0, 2.0 + power_rate_wps / tol)) if tol > 0 else no_fall
    return pull * easing


@numba.njit(cache=True, nogil=True, error_model="numpy")
def obstacle_level_kernel(has_obs: bool, fx: float, fy: float, tz: float, has_clearance: bool,
                          clearance_m: float, d_on_m: float, band_m: float,
                          force_on_n: float) -> float:  # pragma: no cover (compiled)
    """``variable_admittance.obstacle_level``: λ_obs ∈ [0, 1] (``has_obs``/``has_clearance``:
    the force and the clearance are known)."""
    level = 0.0
    if has_clearance:
        if band_m > 0.0:
            level = py_min(1.0, py_max(0.0, (d_on_m + band_m - clearance_m) / band_m))
        elif clearance_m < d_on_m:
            level = 1.0
    if has_obs:
        force = py_max(hypot(fx, fy), abs(tz) / 0.5)
        if force_on_n > 0.0:
            level = py_max(level, py_min(1.0, force / force_on_n))
        elif force > 0.0:
            level = 1.0
    return level


@numba.njit(cache=True, nogil=True, error_model="numpy")
def schedule_kernel(state: FloatArray, law: FloatArray, fx: float, fy: float, wx: float, wy: float,
                    h: float, has_obs: bool, ox: float, oy: float, oz: float, has_clearance: bool,
                    clearance_m: float) -> float:  # pragma: no cover (compiled)
    """``VariableAdmittance.schedule``: advance λ (and the power filter) in ``state``; return λ."""
    power = fx * wx + fy * wy
    alpha = -math.expm1(-2.0 * math.pi * law[L_POWER_HZ] * h)
    p_filt = state[S_P_FILT]
    filtered = p_filt + alpha * (power - p_filt)
    state[S_P_RATE] = state[S_P_RATE] + alpha * ((filtered - p_filt) / h - state[S_P_RATE])
    state[S_P_FILT] = filtered
    speed = hypot(wx, wy)
    along = power / speed if speed > 0.0 else 0.0
    lam_prev = state[S_LAM]
    if speed < law[L_MIN_SPEED] or along <= -law[L_RELEASE]:
        lam = py_min(1.0, lam_prev + h / law[L_RISE])
    else:
        g = fall_drive_kernel(along, state[S_P_RATE], law[L_ENGAGE], law[L_RATE_TOL])
        lam = py_max(0.0, lam_prev - g * h / law[L_FALL])
    lam_obs = obstacle_level_kernel(has_obs, ox, oy, oz, has_clearance, clearance_m,
                                    law[L_OBS_CLEAR], law[L_OBS_BAND], law[L_OBS_FORCE])
    state[S_LAM] = py_max(lam, py_min(lam_obs, lam_prev + h / law[L_RISE]))
    return state[S_LAM]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def resum_kernel(state: FloatArray, window: FloatArray) -> None:  # pragma: no cover (compiled)
    """``VariableAdmittance._resum``: Σh and Σhλ over the window, oldest first (Python's ``sum``
    of the interpreter the module was written on, 3.11: left to right), and no steps since."""
    cap = window.shape[0]
    head, count = int(state[S_HEAD]), int(state[S_COUNT])
    total = 0.0
    weighted = 0.0
    for k in range(count):
        i = (head + k) % cap
        total += window[i, 0]
        weighted += window[i, 0] * window[i, 1]
    state[S_SUM_H] = total
    state[S_SUM_HL] = weighted
    state[S_SINCE] = 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def smooth_kernel(state: FloatArray, window: FloatArray, law: FloatArray, lam: float,
                  h: float) -> float:  # pragma: no cover (compiled)
    """``VariableAdmittance.smooth``: add (h, λ) to the window (a ring of (h, λ) rows, ``state``'s
    head and count; at least one free row) and return the window's level, kept in ``state``."""
    cap = window.shape[0]
    head, count = int(state[S_HEAD]), int(state[S_COUNT])
    tail = (head + count) % cap
    window[tail, 0] = h
    window[tail, 1] = lam
    count += 1
    short_s, fall_s = law[L_SHORT], law[L_LONG]
    if fall_s <= short_s:
        total = 0.0
        for k in range(count):
            total += window[(head + k) % cap, 0]
        while count > 1 and total - window[head, 0] >= short_s - 1e-12:
            total -= window[head, 0]
            head = (head + 1) % cap
            count -= 1
        weighted = 0.0
        steps = 0.0
        for k in range(count):
            i = (head + k) % cap
            weighted += window[i, 0] * window[i, 1]
            steps += window[i, 0]
        state[S_HEAD], state[S_COUNT] = head, count
        state[S_APPLIED] = weighted / steps
        return state[S_APPLIED]
    state[S_SUM_H] = state[S_SUM_H] + h
    state[S_SUM_HL] = state[S_SUM_HL] + h * lam
    state[S_SINCE] = state[S_SINCE] + 1.0
    state[S_HEAD], state[S_COUNT] = head, count
    if state[S_SINCE] >= _RESUM_STEPS:
        resum_kernel(state, window)
    while count > 1 and state[S_SUM_H] - window[head, 0] >= fall_s - 1e-12:
        step, level = window[head, 0], window[head, 1]
        head = (head + 1) % cap
        count -= 1
        state[S_SUM_H] = state[S_SUM_H] - step
        state[S_SUM_HL] = state[S_SUM_HL] - step * level
    state[S_HEAD], state[S_COUNT] = head, count
    weight = 0.0
    level_sum = 0.0
    for k in range(count):
        i = (head + count - 1 - k) % cap
        if weight > 0.0 and weight >= short_s - 1e-12:
            break
        weight += window[i, 0]
        level_sum += window[i, 0] * window[i, 1]
    short = level_sum / weight
    long = state[S_SUM_HL] / state[S_SUM_H]
    state[S_APPLIED] = short if long - short <= 1e-12 else py_min(1.0, long)
    return state[S_APPLIED]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def law_step(state: FloatArray, window: FloatArray, law: FloatArray, fx: float, fy: float,
             wx: float, wy: float, h: float, has_obs: bool, ox: float, oy: float, oz: float,
             has_clearance: bool, clearance_m: float, w0: FloatArray, thesis: FloatArray,
             active: np.ndarray, damping: FloatArray, mass: FloatArray, f_min: FloatArray,
             push_scale: FloatArray, on_rail: bool, band_on: bool, tau: FloatArray,
             band: FloatArray) -> tuple[FloatArray, FloatArray, float, float, float, float, bool,
                                        FloatArray]:  # pragma: no cover (compiled)
    """``VariableAdmittance.step`` after the constant-gain step: the level (schedule, window), the
    scaled base step (:func:`variable_base_step_band`, or :func:`variable_base_step` without the
    low band) and the tank, in ``state`` and ``window``.

    Returns:
        (w1, s, port, harvest, injection, kinetic, refused, f̃) as the base step returns them
        (f̃ zeros without the low band).
    """
    lam = schedule_kernel(state, law, fx, fy, wx, wy, h, has_obs, ox, oy, oz, has_clearance,
                          clearance_m)
    level = smooth_kernel(state, window, law, lam, h)
    if band_on:
        w1, s, port, harvest, injection, kinetic, refused, light = variable_base_step_band(
            w0, thesis, h, active, damping, mass, f_min, push_scale, level, on_rail,
            state[S_TANK], law[L_TANK_MIN], law[L_HARVEST], tau, band)
    else:
        light = np.zeros(3)
        w1, s, port, harvest, injection, kinetic, refused = variable_base_step(
            w0, thesis, h, active, damping, mass, f_min, push_scale, level, on_rail,
            state[S_TANK], law[L_TANK_MIN], law[L_HARVEST])
    if refused:  # λ restarts at 1, the window holds this step at 1
        state[S_LAM] = 1.0
        state[S_APPLIED] = 1.0
        state[S_HEAD], state[S_COUNT] = 0.0, 1.0
        window[0, 0] = h
        window[0, 1] = 1.0
        resum_kernel(state, window)
    state[S_TANK] = py_min(law[L_TANK_MAX], state[S_TANK] + harvest - injection)
    state[S_TANK_MIN_SEEN] = py_min(state[S_TANK_MIN_SEEN], state[S_TANK])
    return w1, s, port, harvest, injection, kinetic, refused, light


# The rows of VariableAdmittance._axes (per base axis x, y, yaw), for variable_step
A_ACTIVE, A_DAMPING, A_MASS, A_FLOOR, A_PUSH_SCALE, A_TAU = range(6)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def variable_step(phi: FloatArray, gamma: FloatArray, s0: FloatArray, f_ext: FloatArray,
                  f_obs: FloatArray, rail: FloatArray, has_rail: bool, state: FloatArray,
                  window: FloatArray, law: FloatArray, measured: bool, vx: float, vy: float,
                  h: float, has_clearance: bool, clearance_m: float, axes: FloatArray,
                  on_rail: bool, band_on: bool, band: FloatArray
                  ) -> tuple[FloatArray, FloatArray, FloatArray, float, float, float, float,
                             FloatArray, bool]:  # pragma: no cover (compiled)
    """``VariableAdmittance.step`` on checked inputs in one call: the constant-gain step of the
    state ``s0`` (``propagate`` with F_obs plus the ``rail`` wrench when ``has_rail``, as numpy
    adds them), then :func:`law_step` (it reads F_obs without the rail, and the measured twist
    (vx, vy) or, without ``measured``, the virtual base twist before the step), then the base
    twist set to the law's. ``axes`` (6, 3): per base axis whether it is damped (1.0 or 0.0), the
    thesis damping and mass, the floor fraction, the push scale and the light band's time
    constant (the ``A_*`` rows; ``VariableAdmittance._axes``).

    Returns:
        (the new state, w1, s, port, harvest, injection, kinetic, f̃, set): ``set`` False when w1
        or the rest of the new state is not finite; the base twist of the new state is then the
        constant-gain step's, for ``TwoMassAdmittance.set_base_twist``'s checks to refuse.
    """
    u_obs = np.empty(f_obs.shape[0])
    for i in range(f_obs.shape[0]):
        u_obs[i] = f_obs[i] + rail[i] if has_rail else f_obs[i]
    s1 = propagate(phi, gamma, s0, f_ext, u_obs)
    w0 = s0[12:15].copy()
    thesis = s1[12:15].copy()
    if not measured:
        vx = w0[0]
        vy = w0[1]
    w1, scale, port, harvest, injection, kinetic, _, light = law_step(
        state, window, law, f_ext[0], f_ext[1], vx, vy, h, True, f_obs[0], f_obs[1], f_obs[2],
        has_clearance, clearance_m, w0, thesis, axes[A_ACTIVE] != 0.0, axes[A_DAMPING],
        axes[A_MASS], axes[A_FLOOR], axes[A_PUSH_SCALE], on_rail, band_on, axes[A_TAU], band)
    ok = True
    for i in range(15):
        if not math.isfinite(s1[i] if i < 12 else w1[i - 12]):
            ok = False
    if ok:
        s1[12] = w1[0]
        s1[13] = w1[1]
        s1[14] = w1[2]
    return s1, w1, scale, port, harvest, injection, kinetic, light, ok
