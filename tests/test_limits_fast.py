"""The rewritten command limits equal the numpy implementation they replaced.

The ``reference_*`` functions below are the implementation of :mod:`loadshare.safety.limits` before
the per-step cost was cut (numpy arrays throughout), copied unchanged apart from their names. Every
test feeds both the same seeded random inputs — limits active and not, joints at and beyond their
limits, the tool speed binding, ``dt = 0``, a previous command beyond a cap, huge finite values —
and asserts identical error messages and identical results: bit for bit, except where the arm's
tool speed enters (the compiled kernel sums ``J q̇`` in index order, numpy's BLAS with fused
multiply-adds), there within 1e-12 (relative, absolute below 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike

from loadshare.arrays import all_finite
from loadshare.arrays import finite_vector as _vec
from loadshare.errors import InputError
from loadshare.io_types import FloatArray
from loadshare.params import IKParams, LimitsParams
from loadshare.safety.limits import (
    BoundedOffset,
    CommandLimiter,
    LimitedCommand,
    LimitedVector,
    bound_ee_offset,
    controlled_stop_joints,
    controlled_stop_twist,
    joint_speed_caps,
    joint_targets,
    limit_base_twist,
    limit_joint_velocities,
)

LIMITS = LimitsParams()
MARGIN = IKParams.limit_margin_rad
DT_NOMINAL = 0.01
SPEED = np.asarray(LIMITS.joint_speed_radps)
LOWER = np.asarray(LIMITS.joint_lower_rad)
UPPER = np.asarray(LIMITS.joint_upper_rad)


# --------------------------------------------------------------------------------------------------
# reference: the numpy implementation before the plain-float rewrite (unchanged but for the names)
# --------------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------------
# inputs and comparisons
# --------------------------------------------------------------------------------------------------
def _assert_same_array(new: object, ref: FloatArray) -> None:
    """Same shape, dtype and every element bit for bit (a NaN equals a NaN, -0.0 is not 0.0)."""
    assert isinstance(new, np.ndarray)
    assert new.dtype == ref.dtype and new.shape == ref.shape
    assert new.tobytes() == ref.tobytes(), (new.tolist(), ref.tolist())


def _assert_close_array(new: object, ref: FloatArray, exact: bool = True) -> None:
    """Bit for bit, or (``exact=False``) within 1e-12 relative (absolute for |ref| < 1)."""
    if exact:
        _assert_same_array(new, ref)
        return
    assert isinstance(new, np.ndarray)
    assert new.dtype == ref.dtype and new.shape == ref.shape
    assert np.all(np.abs(new - ref) <= 1e-12 * np.maximum(1.0, np.abs(ref))), (
        new.tolist(), ref.tolist())


def _assert_same_vector(new: LimitedVector | None, ref: LimitedVector | None,
                        exact: bool = True) -> None:
    assert new is not None and ref is not None
    _assert_close_array(new.value, ref.value, exact)
    _assert_close_array(np.array([new.speed_scale, new.accel_scale]),
                        np.array([ref.speed_scale, ref.accel_scale]), exact)
    assert (new.speed_priority, new.limited) == (ref.speed_priority, ref.limited)
    assert type(new.speed_scale) is float and type(new.accel_scale) is float
    assert type(new.speed_priority) is bool


def _assert_same_command(new: LimitedCommand, ref: LimitedCommand, exact_arm: bool = True) -> None:
    _assert_same_array(new.twist_base, ref.twist_base)
    _assert_close_array(new.joint_velocities_radps, ref.joint_velocities_radps, exact_arm)
    assert (new.base is None) == (ref.base is None) and (new.arm is None) == (ref.arm is None)
    if ref.base is not None:
        _assert_same_vector(new.base, ref.base)
        _assert_same_vector(new.arm, ref.arm, exact_arm)


def _error(call: Callable[[], object]) -> str:
    """The type and message of the exception ``call`` raises ('' when it returns)."""
    try:
        call()
    except Exception as e:
        return f"{type(e).__name__}: {e}"
    return ""


def _random_dt(rng: np.random.Generator) -> float:
    kind = rng.integers(6)
    return [0.0, 0.01, 1.0, 1e-7, -0.01, float(rng.uniform(0.0, 0.05))][kind]


def _random_q(rng: np.random.Generator) -> FloatArray:
    """Joint positions: inside, within the margin of a limit, exactly at one, or beyond it."""
    q = rng.uniform(-5.0, 5.0, 6)
    for i in range(6):
        kind = rng.integers(6)
        if kind == 1:
            q[i] = UPPER[i] - rng.uniform(0.0, 2.0 * MARGIN)
        elif kind == 2:
            q[i] = LOWER[i] + rng.uniform(0.0, 2.0 * MARGIN)
        elif kind == 3:
            q[i] = UPPER[i] if rng.integers(2) else LOWER[i]
        elif kind == 4:
            q[i] = UPPER[i] + rng.uniform(0.0, 0.1) if rng.integers(2) else LOWER[i] - 0.05
    return q


def _random_jacobian(rng: np.random.Generator) -> FloatArray | None:
    """None, a (3, 6) or (6, 6) Jacobian, from gentle to one that makes the tool speed bind."""
    kind = rng.integers(5)
    if kind == 0:
        return None
    J = rng.normal(0.0, [0.1, 0.6, 3.0, 0.6][kind - 1], (6, 6))
    if rng.integers(4) == 0:
        J[:, rng.integers(6)] = 0.0  # a joint that does not move the tool
    return J[:3].copy() if rng.integers(3) == 0 else J


def _random_rates(rng: np.random.Generator, n: int) -> FloatArray:
    kind = rng.integers(6)
    if kind == 0:
        return np.zeros(n)
    if kind == 1:
        return rng.normal(0.0, 0.05, n)  # within every limit
    if kind == 2:
        return rng.normal(0.0, 3.0, n)  # speed limits active
    if kind == 3:
        return rng.normal(0.0, 1.0, n) * 1e150  # huge but finite
    if kind == 4:
        v = rng.normal(0.0, 1.0, n)
        v[rng.integers(n)] = 0.0
        return v
    return rng.choice([-1.0, 1.0], n) * np.asarray(
        LIMITS.joint_speed_radps[:n] if n == 6 else (LIMITS.base_speed_mps, 0.0, 2.0))


# --------------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------------
def test_arm_limits_equal_the_reference_in_every_branch() -> None:
    rng = np.random.default_rng(20240611)
    branches = {"plain": 0, "fraction": 0, "speed_priority": 0, "tool_binding": 0, "dt_zero": 0,
                "no_tool": 0}
    for _ in range(6000):
        J = _random_jacobian(rng)
        q = _random_q(rng)
        qd = _random_rates(rng, 6)
        # The previous command: a realistic one, or one beyond the caps here (the arm moved).
        prev = _random_rates(rng, 6) if rng.integers(2) else 0.9 * qd
        if rng.integers(3) == 0:
            prev = prev * 3.0
        dt = _random_dt(rng)
        margin = [MARGIN, 0.0, 0.3][int(rng.integers(3))]
        ref = reference_limit_joint_velocities(qd, prev, q, dt, LIMITS, J, margin)
        new = limit_joint_velocities(qd, prev, q, dt, LIMITS, J, margin)
        _assert_same_vector(new, ref, exact=J is None)  # bit for bit without the tool speed
        branches["no_tool"] += J is None
        q2 = prev + ref.accel_scale * (ref.speed_scale * qd - prev)
        if ref.speed_priority:
            branches["speed_priority"] += 1
        elif np.array_equal(ref.value, q2):
            branches["plain"] += 1
        else:
            branches["fraction"] += 1
        if J is not None and ref.speed_scale < 1.0 and math.isclose(
                float(np.linalg.norm(J[:3] @ (ref.speed_scale * qd))), LIMITS.tool_speed_mps):
            branches["tool_binding"] += 1
        branches["dt_zero"] += dt <= 0.0
    assert min(branches.values()) >= 50, branches


def test_base_limits_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    active = 0
    for _ in range(4000):
        u = _random_rates(rng, 3)
        prev = _random_rates(rng, 3) if rng.integers(2) else 0.5 * u
        if rng.integers(4) == 0:
            prev = prev * 5.0  # a previous command beyond the speed limits
        dt = _random_dt(rng)
        ref = reference_limit_base_twist(u, prev, dt, LIMITS)
        new = limit_base_twist(u, prev, dt, LIMITS)
        _assert_same_vector(new, ref)
        active += ref.speed_priority
    assert active >= 50


def test_controlled_stops_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(8)
    for _ in range(2000):
        dt = _random_dt(rng)
        prev3, prev6 = _random_rates(rng, 3), _random_rates(rng, 6)
        _assert_same_array(controlled_stop_twist(prev3, dt, LIMITS),
                           reference_controlled_stop_twist(prev3, dt, LIMITS))
        _assert_same_array(controlled_stop_joints(prev6, dt, LIMITS),
                           reference_controlled_stop_joints(prev6, dt, LIMITS))
    # the signed zeros of a completed stop are kept as numpy gave them
    prev = np.array([-1e-6, 0.0, 1e-6, -0.0, 1e-9, -1e-9])
    _assert_same_array(controlled_stop_joints(prev, DT_NOMINAL, LIMITS),
                       reference_controlled_stop_joints(prev, DT_NOMINAL, LIMITS))



def test_joint_speed_caps_and_targets_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(9)
    for _ in range(2000):
        q = _random_q(rng)
        margin = [MARGIN, 0.0, 1e-9, 0.5][int(rng.integers(4))]
        for new, ref in zip(joint_speed_caps(q, LIMITS, margin),
                            reference_joint_speed_caps(q, LIMITS, margin), strict=True):
            _assert_same_array(new, ref)
        qd, dt = _random_rates(rng, 6), _random_dt(rng)
        _assert_same_array(joint_targets(q, qd, dt, LIMITS),
                           reference_joint_targets(q, qd, dt, LIMITS))
    # caps of a non-finite position are computed, not refused, as before; a wrong shape is refused
    q_nan = np.array([math.nan, 0.0, math.inf, -math.inf, 0.0, 0.0])
    for margin in (MARGIN, 0.0):
        for new, ref in zip(joint_speed_caps(q_nan, LIMITS, margin),
                            reference_joint_speed_caps(q_nan, LIMITS, margin), strict=True):
            _assert_same_array(new, ref)
    with pytest.raises(ValueError, match="q_arm"):
        joint_speed_caps(np.zeros(5), LIMITS, MARGIN)
    # a step that would end just past a limit, and signed zeros at a zero bound
    zero_lower = LimitsParams(joint_lower_rad=(0.0,) * 6)
    q = np.array([0.0, -0.0, 1.0, 0.0, 6.0, -0.0])
    qd = np.array([-0.0, 0.0, -200.0, 1.0, 100.0, -1e-300])
    _assert_same_array(joint_targets(q, qd, DT_NOMINAL, zero_lower),
                       reference_joint_targets(q, qd, DT_NOMINAL, zero_lower))


def test_ee_offset_bound_equals_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(10)
    active = 0
    for _ in range(4000):
        x = rng.normal(0.0, [0.05, 0.3, 2.0][int(rng.integers(3))], 6)
        v = _random_rates(rng, 6)
        radius, angle = 0.2, 0.8
        kind = rng.integers(5)
        if kind == 1:  # exactly on the bound, as the projection leaves it
            x[:3] *= radius / float(np.linalg.norm(x[:3]))
            x[3:] *= angle / float(np.linalg.norm(x[3:]))
        elif kind == 2:
            x[:3] = 0.0
        elif kind == 3:
            x *= 1e150
        ref = reference_bound_ee_offset(x, v, radius, angle)
        new = bound_ee_offset(x, v, radius, angle)
        _assert_same_array(new.x_error, ref.x_error)
        _assert_same_array(new.twist_ee_rel, ref.twist_ee_rel)
        assert new.active is ref.active
        active += ref.active
        # the result never aliases the caller's arrays
        assert not np.shares_memory(new.x_error, x) and not np.shares_memory(new.twist_ee_rel, v)
    assert 500 <= active <= 3500


def test_command_limiter_equals_the_reference_over_long_random_runs() -> None:
    rng = np.random.default_rng(11)
    for margin in (MARGIN, 0.0):
        new, ref = CommandLimiter(LIMITS, margin), ReferenceCommandLimiter(LIMITS, margin)
        q = rng.uniform(-1.0, 1.0, 6)
        for k in range(3000):
            kind = rng.integers(12)
            if kind == 0:
                dt = _random_dt(rng)
                _assert_same_command(new.stop(dt), ref.stop(dt), exact_arm=False)
            elif kind == 1:
                tw, qd = _random_rates(rng, 3), _random_rates(rng, 6) * 2.0
                new.reset(tw, qd)
                ref.reset(tw, qd)
            else:
                J = _random_jacobian(rng)
                tw, qd = _random_rates(rng, 3), _random_rates(rng, 6)
                dt = _random_dt(rng)
                # kind 2: the arm moved, so the previous command may now break a cap
                q = (_random_q(rng) if kind == 2
                     else np.clip(q + 0.01 * rng.normal(size=6), LOWER - 0.1, UPPER + 0.1))
                _assert_same_command(new.limit(tw, qd, q, dt, J), ref.limit(tw, qd, q, dt, J),
                                     exact_arm=False)
            _assert_same_array(new.previous_twist, ref._twist)
            _assert_close_array(new.previous_joint_velocities, ref._qdot, exact=False)
            if k % 500 == 0:
                new.reset()
                ref.reset()


def test_limiter_results_do_not_share_memory_with_its_state_or_its_inputs() -> None:
    lim = CommandLimiter(LIMITS)
    tw, qd, q = np.array([0.3, 0.1, 0.2]), np.full(6, 0.01), np.zeros(6)
    cmd = lim.limit(tw, qd, q, DT_NOMINAL)
    before = (lim.previous_twist, lim.previous_joint_velocities)
    cmd.twist_base[:] = 99.0
    cmd.joint_velocities_radps[:] = 99.0
    lim.previous_twist[:] = 99.0
    np.testing.assert_array_equal(lim.previous_twist, before[0])
    np.testing.assert_array_equal(lim.previous_joint_velocities, before[1])
    assert not np.shares_memory(cmd.twist_base, tw) and not np.shares_memory(
        cmd.joint_velocities_radps, qd)
    stop = lim.stop(DT_NOMINAL)
    stop.twist_base[:] = 99.0
    assert not np.any(lim.previous_twist == 99.0)


def test_inputs_of_other_types_and_layouts_give_the_reference_results() -> None:
    rng = np.random.default_rng(12)
    for _ in range(300):
        J = rng.normal(0.0, 3.0, (6, 6))
        q, qd, prev = _random_q(rng), rng.normal(0.0, 3.0, 6), rng.normal(0.0, 1.0, 6)
        whole_body = np.hstack([rng.normal(size=(6, 3)), J])
        layouts = [whole_body[:, 3:],  # as RobotModel.arm_jacobian_base gives it
                   np.asfortranarray(J), np.repeat(J, 2, axis=1)[:, ::2], J.tolist(),
                   J.astype(np.float32), J[:3].tolist()]
        for Jx in layouts:
            _assert_same_vector(limit_joint_velocities(qd, prev, q, DT_NOMINAL, LIMITS, Jx),
                                reference_limit_joint_velocities(qd, prev, q, DT_NOMINAL, LIMITS, Jx),
                                exact=False)
        for conv in (list, tuple, lambda a: a.astype(np.float32), lambda a: np.repeat(a, 2)[::2]):
            _assert_same_vector(
                limit_joint_velocities(conv(qd), conv(prev), conv(q), DT_NOMINAL, LIMITS, None),
                reference_limit_joint_velocities(conv(qd), conv(prev), conv(q), DT_NOMINAL, LIMITS,
                                                 None))
            _assert_same_vector(limit_base_twist(conv(qd[:3]), conv(prev[:3]), 0.01, LIMITS),
                                reference_limit_base_twist(conv(qd[:3]), conv(prev[:3]), 0.01, LIMITS))
            b_new = bound_ee_offset(conv(qd * 0.1), conv(prev), 0.2, 0.8)
            b_ref = reference_bound_ee_offset(conv(qd * 0.1), conv(prev), 0.2, 0.8)
            _assert_same_array(b_new.x_error, b_ref.x_error)
            _assert_same_array(b_new.twist_ee_rel, b_ref.twist_ee_rel)
    ints = [1, 0, -2, 0, 3, 0]
    _assert_same_array(joint_targets(ints, ints, 1, LIMITS),
                       reference_joint_targets(ints, ints, 1, LIMITS))


Pair = tuple[Callable[[], object], Callable[[], object]]

BAD_VECTORS: list[Any] = [
    [math.nan, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, math.inf, 0.0, 0.0, 0.0, 0.0],
    [0.0] * 5,
    [[0.0] * 6],
    ["a", 0.0, 0.0, 0.0, 0.0, 0.0],
    None,
    "abcdef",
    np.array([0.0, 0.0, -math.inf, 0.0, 0.0, 0.0]),
    np.zeros(7),
]
BAD_DT: list[Any] = [math.nan, math.inf, "0.01", True, None, np.float64(0.01), -0.0]
BAD_JACOBIANS: list[Any] = [
    np.zeros((2, 6)),
    np.zeros((6, 5)),
    np.zeros(6),
    np.full((3, 6), math.nan),
    np.diag([1.0, 1.0, 1.0, 1.0, 1.0, math.inf]),
    np.full((6, 6), 1e308),  # finite, with a sum that overflows
    [[1.0] * 6] * 4,
    "J",
]


def _arm_pair(qdot: Any, prev: Any, q: Any, J: Any) -> Pair:
    return (lambda: limit_joint_velocities(qdot, prev, q, 0.01, LIMITS, J),
            lambda: reference_limit_joint_velocities(qdot, prev, q, 0.01, LIMITS, J))


def _limiter_pair(twist: Any, qdot: Any, q: Any, J: Any, dt: Any = 0.01) -> Pair:
    return (lambda: CommandLimiter(LIMITS).limit(twist, qdot, q, dt, J),
            lambda: ReferenceCommandLimiter(LIMITS).limit(twist, qdot, q, dt, J))


def _assert_same_outcome(pairs: list[Pair], *, must_fail: bool) -> None:
    for new, ref in pairs:
        outcome = _error(ref)
        if must_fail:
            assert outcome, "the reference accepts this input: the case tests nothing"
        assert _error(new) == outcome


@pytest.mark.parametrize("bad", BAD_VECTORS)
def test_malformed_vectors_give_the_reference_error_messages(bad: Any) -> None:
    b6 = bad
    b3 = bad[:3] if isinstance(bad, list | np.ndarray) and len(bad) == 6 else bad
    z3, z6 = np.zeros(3), np.zeros(6)
    J = np.eye(6)
    pairs: list[Pair] = [
        (lambda: limit_base_twist(b3, z3, 0.01, LIMITS),
         lambda: reference_limit_base_twist(b3, z3, 0.01, LIMITS)),
        (lambda: limit_base_twist(z3, b3, 0.01, LIMITS),
         lambda: reference_limit_base_twist(z3, b3, 0.01, LIMITS)),
        (lambda: controlled_stop_twist(b3, 0.01, LIMITS),
         lambda: reference_controlled_stop_twist(b3, 0.01, LIMITS)),
        (lambda: controlled_stop_joints(b6, 0.01, LIMITS),
         lambda: reference_controlled_stop_joints(b6, 0.01, LIMITS)),
        (lambda: joint_targets(b6, z6, 0.01, LIMITS),
         lambda: reference_joint_targets(b6, z6, 0.01, LIMITS)),
        (lambda: joint_targets(z6, b6, 0.01, LIMITS),
         lambda: reference_joint_targets(z6, b6, 0.01, LIMITS)),
        (lambda: bound_ee_offset(b6, z6, 0.2, 0.8),
         lambda: reference_bound_ee_offset(b6, z6, 0.2, 0.8)),
        (lambda: bound_ee_offset(z6, b6, 0.2, 0.8),
         lambda: reference_bound_ee_offset(z6, b6, 0.2, 0.8)),
        _arm_pair(b6, z6, z6, J),
        _arm_pair(z6, b6, z6, J),
        _arm_pair(z6, z6, b6, J),
        _limiter_pair(b3, z6, z6, J),
        _limiter_pair(z3, b6, z6, J),
        _limiter_pair(z3, z6, b6, J),
        _limiter_pair(b3, b6, b6, J, math.nan),  # the first bad input is named, as before
        _limiter_pair(z3, b6, b6, J, math.nan),
    ]
    if b6 is not None:  # None is the reset's "at rest"
        pairs.append((lambda: CommandLimiter(LIMITS).reset(b3, z6),
                      lambda: ReferenceCommandLimiter(LIMITS).reset(b3, z6)))
        pairs.append((lambda: CommandLimiter(LIMITS).reset(z3, b6),
                      lambda: ReferenceCommandLimiter(LIMITS).reset(z3, b6)))
    _assert_same_outcome(pairs, must_fail=True)


@pytest.mark.parametrize("dt", BAD_DT)
def test_odd_time_steps_give_the_reference_outcome(dt: Any) -> None:
    z3, z6 = np.zeros(3), np.zeros(6)
    pairs: list[Pair] = [
        (lambda: limit_base_twist(z3, z3, dt, LIMITS),
         lambda: reference_limit_base_twist(z3, z3, dt, LIMITS)),
        (lambda: limit_joint_velocities(z6, z6, z6, dt, LIMITS),
         lambda: reference_limit_joint_velocities(z6, z6, z6, dt, LIMITS)),
        _limiter_pair(z3, z6, z6, None, dt),
        (lambda: CommandLimiter(LIMITS).stop(dt), lambda: ReferenceCommandLimiter(LIMITS).stop(dt)),
        (lambda: controlled_stop_twist(z3, dt, LIMITS),
         lambda: reference_controlled_stop_twist(z3, dt, LIMITS)),
        (lambda: controlled_stop_joints(z6, dt, LIMITS),
         lambda: reference_controlled_stop_joints(z6, dt, LIMITS)),
        (lambda: joint_targets(z6, z6, dt, LIMITS),
         lambda: reference_joint_targets(z6, z6, dt, LIMITS)),
    ]
    _assert_same_outcome(pairs, must_fail=False)


@pytest.mark.parametrize("J", BAD_JACOBIANS)
def test_malformed_jacobians_give_the_reference_outcome(J: Any) -> None:
    z3, z6 = np.zeros(3), np.zeros(6)
    _assert_same_outcome([_arm_pair(z6, z6, z6, J), _limiter_pair(z3, z6, z6, J)],
                         must_fail=not isinstance(J, np.ndarray) or J.shape != (6, 6)
                         or not np.isfinite(J).all())


def test_a_limiter_given_new_limits_applies_them_from_the_next_step() -> None:
    slow = LimitsParams(joint_speed_radps=(0.5,) * 6, joint_accel_radps2=(2.0,) * 6)
    new, ref = CommandLimiter(LIMITS), ReferenceCommandLimiter(LIMITS)
    tw, qd, q = np.array([0.5, 0.0, 0.1]), np.full(6, 2.0), np.zeros(6)
    for limits in (LIMITS, slow, slow, LIMITS):
        new.limits = ref.limits = limits
        _assert_same_command(new.limit(tw, qd, q, 1.0), ref.limit(tw, qd, q, 1.0))
        _assert_same_command(new.stop(0.1), ref.stop(0.1))
    assert np.all(np.abs(new.limit(tw, qd, q, 1.0).joint_velocities_radps) <= 2.09)
    new.limits = slow
    assert np.all(np.abs(new.limit(tw, qd, q, 1.0).joint_velocities_radps) <= 0.5)
