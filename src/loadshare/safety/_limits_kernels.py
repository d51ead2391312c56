"""Compiled (numba) kernels of :mod:`loadshare.safety.limits`: the arm's joint-rate limits and the
base twist's limits.

The maths of :func:`loadshare.safety.limits.limit_joint_velocities` and the controlled stop of the
arm, on float64 arrays, in the operation order the module documents; kept apart so the limits read
without the loops. ``arm`` is the (3, 6) array of joint speed, acceleration and tool-speed bounds
built by the module (see ``_arm_limits`` there).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._exact_math_kernels import hypot
from loadshare.io_types import FloatArray
from loadshare.joint_limits import speed_fraction_toward_limit

STOP_ROUNDING = 1e-9  # a remainder this close to one step of deceleration is stopped at once


@numba.njit(cache=True, nogil=True, error_model="numpy")
def speed_caps(q_arm: FloatArray, arm: FloatArray,
                margin_rad: float) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """:func:`joint_speed_caps` (``arm`` from :func:`_arm_limits`)."""
    cap_up = np.empty(6)
    cap_down = np.empty(6)
    for i in range(6):
        q, speed, lower, upper = q_arm[i], arm[0, i], arm[2, i], arm[3, i]
        cap_up[i] = speed * speed_fraction_toward_limit(upper - q, margin_rad)
        cap_down[i] = -speed * speed_fraction_toward_limit(q - lower, margin_rad)
    return cap_up, cap_down


@numba.njit(cache=True, nogil=True, error_model="numpy")
def rows_times(J_tool_lin: FloatArray, v: FloatArray) -> FloatArray:  # pragma: no cover (compiled)
    """``J_lin @ v`` summed in index order."""
    out = np.zeros(J_tool_lin.shape[0])
    for r in range(J_tool_lin.shape[0]):
        for j in range(6):
            out[r] += J_tool_lin[r, j] * v[j]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def dot(a: FloatArray, b: FloatArray) -> float:  # pragma: no cover (compiled)
    """``a @ b`` summed in index order."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def tool_speed(J_tool_lin: FloatArray, qdot: FloatArray) -> float:  # pragma: no cover (compiled)
    """Tool speed ``|J_lin q̇|`` [m/s] (0 for a Jacobian without rows)."""
    tool = rows_times(J_tool_lin, qdot)
    return math.sqrt(dot(tool, tool))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def arm_speed_scale(qdot: FloatArray, cap_up: FloatArray, cap_down: FloatArray,
                     J_tool_lin: FloatArray, arm: FloatArray,
                     tool_speed_mps: float) -> float:  # pragma: no cover (compiled)
    """The largest s ∈ [0, 1] with s·magnitude ≤ bound for the joint speeds, the position caps and the tool speed.

    The bounds per joint: |q̇| ≤ speed, q̇ ≤ cap_up where q̇ > 0, −q̇ ≤ −cap_down where q̇ < 0; and
    ``|J_lin q̇| ≤ tool_speed_mps``.
    """
    s = 1.0
    for i in range(6):
        v, speed, up, down = qdot[i], arm[0, i], cap_up[i], cap_down[i]
        a = abs(v)
        if a > speed:
            s = min(s, speed / a)
        if v > 0.0 and v > up:
            s = min(s, up / v)
        elif v < 0.0 and a > -down:
            s = min(s, -down / a)
    speed_tool = tool_speed(J_tool_lin, qdot)
    if speed_tool > tool_speed_mps:
        s = min(s, tool_speed_mps / speed_tool)
    return s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def accel_scale(change: FloatArray, accel: FloatArray,
                 dt_s: float) -> float:  # pragma: no cover (compiled)
    """The largest s ∈ [0, 1] with s·|change| ≤ ``accel · dt_s`` for every joint."""
    s = 1.0
    for i in range(change.shape[0]):
        bound = accel[i] * dt_s
        if abs(change[i]) > bound:
            s = min(s, bound / abs(change[i]))
    return s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def stop_joints(qdot_prev: FloatArray, accel: FloatArray,
                 dt_s: float) -> FloatArray:  # pragma: no cover (compiled)
    """:func:`controlled_stop_joints` (``dt_s`` ≥ 0)."""
    f = accel_scale(qdot_prev, accel, dt_s)
    return qdot_prev * (0.0 if f >= 1.0 - STOP_ROUNDING else 1.0 - f)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def largest_fraction(start: FloatArray, direction: FloatArray, cap_up: FloatArray,
                      cap_down: FloatArray, J_tool_lin: FloatArray, arm: FloatArray,
                      tool_speed_mps: float) -> float:  # pragma: no cover (compiled)
    """Largest λ ∈ [0, 1] with ``start + λ direction`` within every speed-type cap (−1: not even 0)."""
    room = 1.0
    for i in range(6):
        upper, lower = min(cap_up[i], arm[0, i]), max(cap_down[i], -arm[0, i])
        if start[i] > upper + 1e-12 or start[i] < lower - 1e-12:
            return -1.0
        if direction[i] > 0.0:
            room = min(room, (upper - start[i]) / direction[i])
        elif direction[i] < 0.0:
            room = min(room, (lower - start[i]) / direction[i])
    lam = min(1.0, room)
    if J_tool_lin.shape[0] > 0:
        # |J (start + λ d)|² ≤ V²: a λ² + b λ + c ≤ 0 with c ≤ 0 at a feasible start.
        js = rows_times(J_tool_lin, start)
        jd = rows_times(J_tool_lin, direction)
        a, b = dot(jd, jd), 2.0 * dot(js, jd)
        c = dot(js, js) - tool_speed_mps ** 2
        if c > 1e-12:
            return -1.0
        if a > 0.0:
            lam = min(lam, (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a))
    return max(lam, 0.0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def limit_arm(qdot_arm: FloatArray, qdot_prev: FloatArray, q_arm: FloatArray, dt_s: float,
               J_tool_lin: FloatArray, arm: FloatArray, tool_speed_mps: float, margin_rad: float,
               out: FloatArray) -> tuple[float, float, bool]:  # pragma: no cover (compiled)
    """:func:`limit_joint_velocities` of checked inputs (dt_s ≥ 0) into ``out``.

    Returns:
        (speed_scale, accel_scale, speed_priority) of the :class:`LimitedVector`.
    """
    cap_up, cap_down = speed_caps(q_arm, arm, margin_rad)
    s_v = arm_speed_scale(qdot_arm, cap_up, cap_down, J_tool_lin, arm, tool_speed_mps)
    change = s_v * qdot_arm - qdot_prev
    s_a = accel_scale(change, arm[1], dt_s)
    q2 = qdot_prev + s_a * change
    if arm_speed_scale(q2, cap_up, cap_down, J_tool_lin, arm, tool_speed_mps) >= 1.0:
        out[:] = q2
        return s_v, s_a, False
    # The previous command breaks a speed-type cap here (the arm moved): between prev braked once and
    # q2 — both within the acceleration limits — take the point nearest q2 that meets every cap.
    braked = stop_joints(qdot_prev, arm[1], dt_s)
    lam = largest_fraction(braked, q2 - braked, cap_up, cap_down, J_tool_lin, arm, tool_speed_mps)
    if lam >= 0.0:
        out[:] = braked + lam * (q2 - braked)
        return s_v, s_a, False
    s_p = arm_speed_scale(braked, cap_up, cap_down, J_tool_lin, arm, tool_speed_mps)
    out[:] = s_p * braked
    return s_v, s_a, True


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _scale2(m1: float, b1: float, m2: float, b2: float) -> float:  # pragma: no cover (compiled)
    """The largest s ∈ [0, 1] with s·m1 ≤ b1 and s·m2 ≤ b2 (a zero bound on a non-zero magnitude
    gives 0): the base limits' one scale law."""
    s = 1.0
    if m1 > b1:
        s = b1 / m1
    if m2 > b2:
        s = min(s, b2 / m2)
    return s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def base_speed_scale_of(vx: float, vy: float, wz: float, speed: float,
                        yaw_rate: float) -> float:  # pragma: no cover (compiled)
    """The factor bringing (vx, vy, wz) within the linear-speed and yaw-rate limits."""
    return _scale2(hypot(vx, vy), speed, abs(wz), yaw_rate)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def base_accel_scale_of(cx: float, cy: float, cz: float, dt: float, accel: float,
                        yaw_accel: float) -> float:  # pragma: no cover (compiled)
    """The factor bringing a change (cx, cy, cz) of the base twist over ``dt`` within the
    acceleration limits."""
    return _scale2(hypot(cx, cy), accel * dt, abs(cz), yaw_accel * dt)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def limit_base_floats(vx: float, vy: float, wz: float, px: float, py: float, pz: float,
                      dt: float, speed: float, yaw_rate: float, accel: float, yaw_accel: float
                      ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """The base twist's limits: speed, then acceleration from (px, py, pz), then speed again.
    Returns the limited (x, y, z) and the three scales (speed, acceleration, final speed)."""
    s_v = base_speed_scale_of(vx, vy, wz, speed, yaw_rate)
    cx, cy, cz = s_v * vx - px, s_v * vy - py, s_v * wz - pz
    s_a = base_accel_scale_of(cx, cy, cz, dt, accel, yaw_accel)
    ux, uy, uz = px + s_a * cx, py + s_a * cy, pz + s_a * cz
    s_p = base_speed_scale_of(ux, uy, uz, speed, yaw_rate)
    return s_p * ux, s_p * uy, s_p * uz, s_v, s_a, s_p


@numba.njit(cache=True, nogil=True, error_model="numpy")
def limited_base(u: FloatArray, prev: FloatArray, dt: float, speed: float, yaw_rate: float,
                 accel: float, yaw_accel: float) -> FloatArray:  # pragma: no cover (compiled)
    """The limited twist of :func:`limit_base_floats` for float64 (3,) arrays."""
    x, y, z, _, _, _ = limit_base_floats(u[0], u[1], u[2], prev[0], prev[1], prev[2], dt, speed,
                                         yaw_rate, accel, yaw_accel)
    out = np.empty(3)
    out[0] = x
    out[1] = y
    out[2] = z
    return out


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _norm3(x: float, y: float, z: float) -> float:  # pragma: no cover (compiled)
    """|(x, y, z)| as ``np.linalg.norm`` of a 3-vector rounds it (``sqrt(v.dot(v))``: numpy's
    BLAS sums three products in order, unfused; ``tests/test_limits_kernels.py``)."""
    return math.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _bound_ball(x: FloatArray, v: FloatArray, j: int, radius: float, x_out: FloatArray,
                v_out: FloatArray) -> None:  # pragma: no cover (compiled)
    """x[j:j+3] projected onto the ball of ``radius`` and v[j:j+3] without its outward part (x on
    or beyond it), into the same entries of ``x_out`` and ``v_out``."""
    r = _norm3(x[j], x[j + 1], x[j + 2])
    d0, d1, d2 = x[j] / r, x[j + 1] / r, x[j + 2] / r
    outward = v[j] * d0 + v[j + 1] * d1 + v[j + 2] * d2
    if outward > 0.0:
        v_out[j], v_out[j + 1], v_out[j + 2] = v[j] - outward * d0, v[j + 1] - outward * d1, \
            v[j + 2] - outward * d2
    scale = radius / r
    x_out[j], x_out[j + 1], x_out[j + 2] = x[j] * scale, x[j + 1] * scale, x[j + 2] * scale


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bounded_ee_offset(x_error: FloatArray, twist_ee_rel: FloatArray, max_offset_m: float,
                      max_angle_rad: float
                      ) -> tuple[FloatArray, FloatArray, bool]:  # pragma: no cover (compiled)
    """:func:`~loadshare.safety.limits.bound_ee_offset` of finite (6,) float64 arrays: (the
    bounded X_error, the twist without its outward parts, whether a bound changed anything), new
    arrays."""
    x_out = x_error.copy()
    v_out = twist_ee_rel.copy()
    p_inside = _norm3(x_error[0], x_error[1], x_error[2]) < max_offset_m
    r_inside = _norm3(x_error[3], x_error[4], x_error[5]) < max_angle_rad
    if not p_inside:
        _bound_ball(x_error, twist_ee_rel, 0, max_offset_m, x_out, v_out)
    if not r_inside:
        _bound_ball(x_error, twist_ee_rel, 3, max_angle_rad, x_out, v_out)
    return x_out, v_out, not (p_inside and r_inside)
