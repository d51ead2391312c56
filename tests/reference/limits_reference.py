"""Test-only: the command limits of :mod:`loadshare.safety.limits` before the per-step cost was cut
(numpy arrays throughout), copied unchanged apart from their names; ``tests/test_limits_kernels.py``
checks the rewritten limits and their compiled kernels against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare.arrays import all_finite
from loadshare.arrays import finite_vector as _vec
from loadshare.errors import InputError
from loadshare.io_types import FloatArray
from loadshare.params import IKParams, LimitsParams
from loadshare.safety.limits import BoundedOffset, LimitedCommand, LimitedVector

_REFERENCE_STOP_ROUNDING = 1e-9


def _reference_dt(dt_s: float) -> float:
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not math.isfinite(dt_s):
        raise InputError(f"dt_s = {dt_s!r}: must be a finite number of seconds")
    return max(float(dt_s), 0.0)


def _reference_scale2(m1: float, b1: float, m2: float, b2: float) -> float:
    s = 1.0
    if m1 > b1:
        s = b1 / m1
    if m2 > b2:
        s = min(s, b2 / m2)
    return s


def reference_base_speed_scale(twist_base: FloatArray, limits: LimitsParams) -> float:
    return _reference_scale2(math.hypot(twist_base[0], twist_base[1]), limits.base_speed_mps,
                             abs(twist_base[2]), limits.base_yaw_rate_radps)


def reference_base_accel_scale(change: FloatArray, dt_s: float, limits: LimitsParams) -> float:
    return _reference_scale2(math.hypot(change[0], change[1]), limits.base_accel_mps2 * dt_s,
                             abs(change[2]), limits.base_yaw_accel_radps2 * dt_s)


def reference_limit_base_twist(twist_base: ArrayLike, twist_prev: ArrayLike, dt_s: float,
                               limits: LimitsParams) -> LimitedVector:
    u = _vec("twist_base", twist_base, 3)
    prev = _vec("twist_prev", twist_prev, 3)
    dt = _reference_dt(dt_s)
    s_v = reference_base_speed_scale(u, limits)
    u1 = s_v * u
    s_a = reference_base_accel_scale(u1 - prev, dt, limits)
    u2 = prev + s_a * (u1 - prev)
    s_p = reference_base_speed_scale(u2, limits)
    return LimitedVector(s_p * u2, s_v, s_a, s_p < 1.0)


def reference_controlled_stop_twist(twist_prev: ArrayLike, dt_s: float,
                                    limits: LimitsParams) -> FloatArray:
    prev = _vec("twist_prev", twist_prev, 3)
    f = reference_base_accel_scale(prev, _reference_dt(dt_s), limits)
    return prev * (0.0 if f >= 1.0 - _REFERENCE_STOP_ROUNDING else 1.0 - f)


def reference_joint_speed_caps(q_arm: FloatArray, limits: LimitsParams,
                               margin_rad: float) -> tuple[FloatArray, FloatArray]:
    up, down = [], []
    for q, speed, lower, upper in zip(q_arm.tolist(), limits.joint_speed_radps,
                                      limits.joint_lower_rad, limits.joint_upper_rad, strict=True):
        if margin_rad > 0.0:
            f_up = min(max((upper - q) / margin_rad, 0.0), 1.0)
            f_down = min(max((q - lower) / margin_rad, 0.0), 1.0)
        else:
            f_up, f_down = float(q < upper), float(q > lower)
        up.append(speed * f_up)
        down.append(-speed * f_down)
    return np.array(up), np.array(down)


def _reference_arm_speed_scale(qdot: FloatArray, cap_up: FloatArray, cap_down: FloatArray,
                               J_tool_lin: FloatArray | None, limits: LimitsParams) -> float:
    s = 1.0
    for v, speed, up, down in zip(qdot.tolist(), limits.joint_speed_radps, cap_up.tolist(),
                                  cap_down.tolist(), strict=True):
        a = abs(v)
        if a > speed:
            s = min(s, speed / a)
        if v > 0.0 and v > up:
            s = min(s, up / v)
        elif v < 0.0 and a > -down:
            s = min(s, -down / a)
    if J_tool_lin is not None:
        tool = J_tool_lin @ qdot
        speed_tool = math.sqrt(float(tool @ tool))
        if speed_tool > limits.tool_speed_mps:
            s = min(s, limits.tool_speed_mps / speed_tool)
    return s


def _reference_accel_scale(change: FloatArray, accel: tuple[float, ...], dt_s: float) -> float:
    s = 1.0
    for c, a in zip(change.tolist(), accel, strict=True):
        bound = a * dt_s
        if abs(c) > bound:
            s = min(s, bound / abs(c))
    return s


def reference_limit_joint_velocities(qdot_arm: ArrayLike, qdot_prev: ArrayLike, q_arm: ArrayLike,
                                     dt_s: float, limits: LimitsParams,
                                     J_tool: ArrayLike | None = None,
                                     margin_rad: float = IKParams.limit_margin_rad) -> LimitedVector:
    qd = _vec("qdot_arm", qdot_arm, 6)
    prev = _vec("qdot_prev", qdot_prev, 6)
    q = _vec("q_arm", q_arm, 6)
    dt = _reference_dt(dt_s)
    J_lin = None
    if J_tool is not None:
        J = np.asarray(J_tool, dtype=np.float64)
        if J.ndim != 2 or J.shape[1] != 6 or J.shape[0] not in (3, 6) or not all_finite(J):
            raise InputError(f"J_tool has shape {J.shape}: must be a finite (3, 6) or (6, 6) matrix")
        J_lin = J[:3]
    cap_up, cap_down = reference_joint_speed_caps(q, limits, margin_rad)
    s_v = _reference_arm_speed_scale(qd, cap_up, cap_down, J_lin, limits)
    q1 = s_v * qd
    change = q1 - prev
    s_a = _reference_accel_scale(change, limits.joint_accel_radps2, dt)
    q2 = prev + s_a * change
    if _reference_arm_speed_scale(q2, cap_up, cap_down, J_lin, limits) >= 1.0:
        return LimitedVector(q2, s_v, s_a, False)
    braked = reference_controlled_stop_joints(prev, dt, limits)
    lam = _reference_largest_fraction(braked, q2 - braked, cap_up, cap_down, J_lin, limits)
    if lam is not None:
        return LimitedVector(braked + lam * (q2 - braked), s_v, s_a, False)
    s_p = _reference_arm_speed_scale(braked, cap_up, cap_down, J_lin, limits)
    return LimitedVector(s_p * braked, s_v, s_a, True)


def _reference_largest_fraction(start: FloatArray, direction: FloatArray, cap_up: FloatArray,
                                cap_down: FloatArray, J_lin: FloatArray | None,
                                limits: LimitsParams) -> float | None:
    speed = np.asarray(limits.joint_speed_radps)
    upper = np.minimum(cap_up, speed)
    lower = np.maximum(cap_down, -speed)
    if np.any(start > upper + 1e-12) or np.any(start < lower - 1e-12):
        return None
    lam = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(direction > 0.0, (upper - start) / direction,
                        np.where(direction < 0.0, (lower - start) / direction, np.inf))
    lam = min(lam, float(np.min(room, initial=1.0)))
    if J_lin is not None:
        js, jd = J_lin @ start, J_lin @ direction
        a, b, c = float(jd @ jd), 2.0 * float(js @ jd), float(js @ js) - limits.tool_speed_mps ** 2
        if c > 1e-12:
            return None
        if a > 0.0:
            lam = min(lam, (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a))
    return max(lam, 0.0)


def reference_controlled_stop_joints(qdot_prev: ArrayLike, dt_s: float,
                                     limits: LimitsParams) -> FloatArray:
    prev = _vec("qdot_prev", qdot_prev, 6)
    f = _reference_accel_scale(prev, limits.joint_accel_radps2, _reference_dt(dt_s))
    return prev * (0.0 if f >= 1.0 - _REFERENCE_STOP_ROUNDING else 1.0 - f)


def reference_joint_targets(q_arm: ArrayLike, qdot_arm: ArrayLike, dt_s: float,
                            limits: LimitsParams) -> FloatArray:
    q = _vec("q_arm", q_arm, 6)
    qd = _vec("qdot_arm", qdot_arm, 6)
    return np.clip(q + _reference_dt(dt_s) * qd, np.asarray(limits.joint_lower_rad),
                   np.asarray(limits.joint_upper_rad))


def _reference_bound_ball(x: FloatArray, v: FloatArray,
                          radius: float) -> tuple[FloatArray, FloatArray, bool]:
    r = float(np.linalg.norm(x))
    if r < radius:
        return x, v, False
    direction = x / r
    outward = float(v @ direction)
    v_out = v - outward * direction if outward > 0.0 else v
    return x * (radius / r), v_out, True


def reference_bound_ee_offset(x_error: ArrayLike, twist_ee_rel: ArrayLike, max_offset_m: float,
                              max_angle_rad: float) -> BoundedOffset:
    x = _vec("x_error", x_error, 6)
    v = _vec("twist_ee_rel", twist_ee_rel, 6)
    p, vp, a1 = _reference_bound_ball(x[:3], v[:3], max_offset_m)
    r, vr, a2 = _reference_bound_ball(x[3:], v[3:], max_angle_rad)
    return BoundedOffset(np.concatenate([p, r]), np.concatenate([vp, vr]), a1 or a2)


@dataclass
class ReferenceCommandLimiter:
    """The stateful wrapper before the rewrite (previous command as numpy arrays)."""

    limits: LimitsParams
    margin_rad: float = IKParams.limit_margin_rad

    def __post_init__(self) -> None:
        self._twist = np.zeros(3)
        self._qdot = np.zeros(6)

    def reset(self, twist_base: ArrayLike | None = None,
              joint_velocities: ArrayLike | None = None) -> None:
        self._twist = np.zeros(3) if twist_base is None else _vec("twist_base", twist_base, 3).copy()
        self._qdot = (np.zeros(6) if joint_velocities is None
                      else _vec("joint_velocities", joint_velocities, 6).copy())

    def limit(self, twist_base: ArrayLike, joint_velocities: ArrayLike, q_arm: ArrayLike,
              dt_s: float, J_tool: ArrayLike | None = None) -> LimitedCommand:
        base = reference_limit_base_twist(twist_base, self._twist, dt_s, self.limits)
        arm = reference_limit_joint_velocities(joint_velocities, self._qdot, q_arm, dt_s,
                                               self.limits, J_tool, self.margin_rad)
        self._twist = base.value.copy()
        self._qdot = arm.value.copy()
        return LimitedCommand(base.value, arm.value, base, arm)

    def stop(self, dt_s: float) -> LimitedCommand:
        self._twist = reference_controlled_stop_twist(self._twist, dt_s, self.limits)
        self._qdot = reference_controlled_stop_joints(self._qdot, dt_s, self.limits)
        return LimitedCommand(self._twist.copy(), self._qdot.copy())
