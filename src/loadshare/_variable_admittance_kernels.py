"""Compiled (numba) kernels of :mod:`loadshare.variable_admittance`: the per-step arithmetic of the
scheduled base damping on its three axes, operation for operation the numpy law it replaced (kept in
``tests/reference/variable_admittance.py``), so the results are equal to the bit."""

from __future__ import annotations

import math

import numba
import numpy as np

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
