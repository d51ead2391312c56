"""Limits on every command by direction-preserving scaling, the controlled stop, the EE offset bound.

Each command vector gets one scale factor, never per-axis clipping (issue 5 item 2): the base twist
(vx, vy, wz) is one vector, the arm joint rates (q1dot..q6dot) another. They are scaled separately,
so that an arm limit never weakens the braking the safety filter asks of the base.

Order, and why:

1. **Speed-type limits** scale the vector toward zero: base linear speed ``|(vx, vy)|`` and yaw rate;
   joint speeds, tool speed ``|J_lin q̇|`` (the arm's own tool speed, as the UR safety system
   measures it) and the joint position margins (speed toward a limit at most
   ``joint_speed · distance / margin``, the cap the IK uses).
2. **Acceleration limits** scale the change from the previous command: ``u = u_prev + s (u₁ − u_prev)``
   with one ``s`` for the whole vector (``|Δ(vx, vy)| ≤ a dt``, ``|Δwz| ≤ α dt``, ``|Δq̇ᵢ| ≤ aᵢ dt``).
   Since every speed-type set is convex and contains ``u_prev`` when it held at the previous step,
   the result still satisfies step 1.
3. Only when ``u_prev`` itself violates a speed-type limit at the present configuration (the tool
   speed or a position margin, after the arm moved) can step 2 break step 1. Then the result is the
   point nearest the step-2 command, on the segment from ``u_prev`` braked once (controlled stop)
   to it, that meets every speed-type limit — both endpoints are within the acceleration limits.
   If even the braked ``u_prev`` breaks a speed-type limit, **speed has priority**: it is scaled
   toward zero (the acceleration limit may then not hold, reported as ``speed_priority``).
   Constant limits (base speeds, joint speeds) never trigger this, so for the base both kinds of
   limit always hold.

The controlled stop (faults, watchdogs) decelerates each vector with one factor at the largest rate
every acceleration limit allows, so it reaches zero in ``max(|v|/a, |wz|/α)`` and then holds.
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

_STOP_ROUNDING = 1e-9  # a remainder this close to one step of deceleration is stopped at once


def _dt(dt_s: float) -> float:
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not math.isfinite(dt_s):
        raise InputError(f"dt_s = {dt_s!r}: must be a finite number of seconds")
    return max(float(dt_s), 0.0)


def scale_for(magnitudes: ArrayLike, bounds: ArrayLike) -> float:
    """The largest factor s ∈ [0, 1] with ``s · magnitudes ≤ bounds`` element-wise.

    Args:
        magnitudes: non-negative magnitudes (speeds, changes).
        bounds: their non-negative bounds; a zero bound with a non-zero magnitude gives 0.

    Returns:
        The common scale factor (1 when nothing exceeds its bound).
    """
    m = np.asarray(magnitudes, dtype=np.float64)
    lim = np.asarray(bounds, dtype=np.float64)
    over = m > lim
    if not np.any(over):
        return 1.0
    return float(np.min(lim[over] / m[over]))


# --------------------------------------------------------------------------------------------------
# base twist
# --------------------------------------------------------------------------------------------------
def _scale2(m1: float, b1: float, m2: float, b2: float) -> float:
    """:func:`scale_for` of two magnitudes, in plain floats (the base's hot path)."""
    s = 1.0
    if m1 > b1:
        s = b1 / m1
    if m2 > b2:
        s = min(s, b2 / m2)
    return s


def base_speed_scale(twist_base: FloatArray, limits: LimitsParams) -> float:
    """Factor bringing the base twist within the linear-speed and yaw-rate limits."""
    return _scale2(math.hypot(twist_base[0], twist_base[1]), limits.base_speed_mps,
                   abs(twist_base[2]), limits.base_yaw_rate_radps)


def base_accel_scale(change: FloatArray, dt_s: float, limits: LimitsParams) -> float:
    """Factor bringing a change of the base twist over ``dt_s`` within the acceleration limits."""
    return _scale2(math.hypot(change[0], change[1]), limits.base_accel_mps2 * dt_s,
                   abs(change[2]), limits.base_yaw_accel_radps2 * dt_s)


@dataclass(frozen=True)
class LimitedVector:
    """A command vector after the limits.

    Attributes:
        value: the limited vector.
        speed_scale: factor of step 1 (speed-type limits), 1 = untouched.
        accel_scale: factor of step 2 on the change from the previous command, 1 = untouched.
        speed_priority: True when step 3 had to scale again (the acceleration limit then may not hold).
    """

    value: FloatArray
    speed_scale: float
    accel_scale: float
    speed_priority: bool = False

    @property
    def limited(self) -> bool:
        """Whether any limit changed the vector."""
        return self.speed_scale < 1.0 or self.accel_scale < 1.0 or self.speed_priority


def limit_base_twist(twist_base: ArrayLike, twist_prev: ArrayLike, dt_s: float,
                     limits: LimitsParams) -> LimitedVector:
    """Base twist within speed and acceleration limits, by direction-preserving scaling.

    Args:
        twist_base: (3,) desired (vx, vy, wz) in ``base_link`` [m/s, m/s, rad/s].
        twist_prev: (3,) the previous command.
        dt_s: time since the previous command [s] (≤ 0 holds the previous command).
        limits: Ridgeback limits.

    Returns:
        The :class:`LimitedVector`.
    """
    u = _vec("twist_base", twist_base, 3)
    prev = _vec("twist_prev", twist_prev, 3)
    dt = _dt(dt_s)
    s_v = base_speed_scale(u, limits)
    u1 = s_v * u
    s_a = base_accel_scale(u1 - prev, dt, limits)
    u2 = prev + s_a * (u1 - prev)
    s_p = base_speed_scale(u2, limits)
    return LimitedVector(s_p * u2, s_v, s_a, s_p < 1.0)


def controlled_stop_twist(twist_prev: ArrayLike, dt_s: float, limits: LimitsParams) -> FloatArray:
    """One step of the controlled stop: decelerate the base twist toward zero at the limits.

    Args:
        twist_prev: (3,) the previous command [m/s, m/s, rad/s].
        dt_s: step [s].
        limits: Ridgeback limits.

    Returns:
        (3,) ``twist_prev · (1 − f)`` with the largest f ≤ 1 every acceleration limit allows.
    """
    prev = _vec("twist_prev", twist_prev, 3)
    f = base_accel_scale(prev, _dt(dt_s), limits)
    return prev * (0.0 if f >= 1.0 - _STOP_ROUNDING else 1.0 - f)


# --------------------------------------------------------------------------------------------------
# arm joint rates
# --------------------------------------------------------------------------------------------------
def joint_speed_caps(q_arm: FloatArray, limits: LimitsParams,
                     margin_rad: float) -> tuple[FloatArray, FloatArray]:
    """Largest rates toward the upper (≥ 0) and lower (≤ 0) joint limits [rad/s].

    Within ``margin_rad`` of a limit the speed toward it falls linearly to zero at the limit (the
    cap of :class:`loadshare.ik.TaskPriorityIK`).
    """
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


def _arm_speed_scale(qdot: FloatArray, cap_up: FloatArray, cap_down: FloatArray,
                     J_tool_lin: FloatArray | None, limits: LimitsParams) -> float:
    """:func:`scale_for` of the joint speeds, the position caps and the tool speed (plain floats).

    The bounds per joint: |q̇| ≤ speed, q̇ ≤ cap_up where q̇ > 0, −q̇ ≤ −cap_down where q̇ < 0.
    """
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
        speed_tool = math.sqrt(float(tool @ tool))  # as numpy.linalg.norm computes it
        if speed_tool > limits.tool_speed_mps:
            s = min(s, limits.tool_speed_mps / speed_tool)
    return s


def _accel_scale(change: FloatArray, accel: tuple[float, ...], dt_s: float) -> float:
    """:func:`scale_for` of |change| against ``accel · dt_s`` (plain floats)."""
    s = 1.0
    for c, a in zip(change.tolist(), accel, strict=True):
        bound = a * dt_s
        if abs(c) > bound:
            s = min(s, bound / abs(c))
    return s


def limit_joint_velocities(qdot_arm: ArrayLike, qdot_prev: ArrayLike, q_arm: ArrayLike, dt_s: float,
                           limits: LimitsParams, J_tool: ArrayLike | None = None,
                           margin_rad: float = IKParams.limit_margin_rad) -> LimitedVector:
    """Arm joint rates within speed, tool-speed, position-margin and acceleration limits.

    Args:
        qdot_arm: (6,) desired joint rates [rad/s].
        qdot_prev: (6,) the previous command [rad/s].
        q_arm: (6,) measured joint positions [rad] (for the position margins).
        dt_s: time since the previous command [s].
        limits: UR10 limits.
        J_tool: (3, 6) or (6, 6) arm Jacobian of the tool point (linear rows first) in any fixed
            axes, e.g. ``RobotModel.arm_jacobian_base(q_arm, "grasp")``; None skips the tool speed.
        margin_rad: distance to a position limit where the speed cap starts [rad].

    Returns:
        The :class:`LimitedVector`.
    """
    qd = _vec("qdot_arm", qdot_arm, 6)
    prev = _vec("qdot_prev", qdot_prev, 6)
    q = _vec("q_arm", q_arm, 6)
    dt = _dt(dt_s)
    J_lin = None
    if J_tool is not None:
        J = np.asarray(J_tool, dtype=np.float64)
        if J.ndim != 2 or J.shape[1] != 6 or J.shape[0] not in (3, 6) or not all_finite(J):
            raise InputError(f"J_tool has shape {J.shape}: must be a finite (3, 6) or (6, 6) matrix")
        J_lin = J[:3]
    cap_up, cap_down = joint_speed_caps(q, limits, margin_rad)
    s_v = _arm_speed_scale(qd, cap_up, cap_down, J_lin, limits)
    q1 = s_v * qd
    change = q1 - prev
    s_a = _accel_scale(change, limits.joint_accel_radps2, dt)
    q2 = prev + s_a * change
    if _arm_speed_scale(q2, cap_up, cap_down, J_lin, limits) >= 1.0:
        return LimitedVector(q2, s_v, s_a, False)
    # The previous command breaks a speed-type cap here (the arm moved): between prev braked once and
    # q2 — both within the acceleration limits — take the point nearest q2 that meets every cap.
    braked = controlled_stop_joints(prev, dt, limits)
    lam = _largest_fraction(braked, q2 - braked, cap_up, cap_down, J_lin, limits)
    if lam is not None:
        return LimitedVector(braked + lam * (q2 - braked), s_v, s_a, False)
    s_p = _arm_speed_scale(braked, cap_up, cap_down, J_lin, limits)
    return LimitedVector(s_p * braked, s_v, s_a, True)


def _largest_fraction(start: FloatArray, direction: FloatArray, cap_up: FloatArray,
                      cap_down: FloatArray, J_lin: FloatArray | None,
                      limits: LimitsParams) -> float | None:
    """Largest λ ∈ [0, 1] with ``start + λ direction`` within every speed-type cap (None: not even 0)."""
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
        # |J (start + λ d)|² ≤ V²: a λ² + b λ + c ≤ 0 with c ≤ 0 at a feasible start.
        js, jd = J_lin @ start, J_lin @ direction
        a, b, c = float(jd @ jd), 2.0 * float(js @ jd), float(js @ js) - limits.tool_speed_mps ** 2
        if c > 1e-12:
            return None
        if a > 0.0:
            lam = min(lam, (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a))
    return max(lam, 0.0)


def controlled_stop_joints(qdot_prev: ArrayLike, dt_s: float, limits: LimitsParams) -> FloatArray:
    """One step of the controlled stop of the arm: joint rates toward zero at the accel limits.

    Args:
        qdot_prev: (6,) the previous command [rad/s].
        dt_s: step [s].
        limits: UR10 limits.

    Returns:
        (6,) ``qdot_prev · (1 − f)`` with the largest f ≤ 1 every joint acceleration limit allows.
    """
    prev = _vec("qdot_prev", qdot_prev, 6)
    f = _accel_scale(prev, limits.joint_accel_radps2, _dt(dt_s))
    return prev * (0.0 if f >= 1.0 - _STOP_ROUNDING else 1.0 - f)


def joint_targets(q_arm: ArrayLike, qdot_arm: ArrayLike, dt_s: float,
                  limits: LimitsParams) -> FloatArray:
    """Joint position targets ``q + dt q̇`` clipped to the joint range [rad]."""
    q = _vec("q_arm", q_arm, 6)
    qd = _vec("qdot_arm", qdot_arm, 6)
    return np.clip(q + _dt(dt_s) * qd, np.asarray(limits.joint_lower_rad),
                   np.asarray(limits.joint_upper_rad))


# --------------------------------------------------------------------------------------------------
# end-effector offset from X_eq
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BoundedOffset:
    """X_error and the relative EE twist after the workspace bound.

    Attributes:
        x_error: (6,) [m, rad] position within ``max_offset_m``, rotation angle within ``max_angle_rad``.
        twist_ee_rel: (6,) [m/s, rad/s] with the outward part removed where a bound is reached.
        active: whether either bound changed anything.
    """

    x_error: FloatArray
    twist_ee_rel: FloatArray
    active: bool


def _bound_ball(x: FloatArray, v: FloatArray, radius: float) -> tuple[FloatArray, FloatArray, bool]:
    r = float(np.linalg.norm(x))
    if r < radius:
        return x, v, False
    direction = x / r
    outward = float(v @ direction)
    v_out = v - outward * direction if outward > 0.0 else v
    return x * (radius / r), v_out, True


def bound_ee_offset(x_error: ArrayLike, twist_ee_rel: ArrayLike, max_offset_m: float,
                    max_angle_rad: float) -> BoundedOffset:
    """Keep the EE offset from X_eq (6.5) inside a ball approximating the arm's workspace.

    At the bound the offset is projected onto the ball and the outward component of the velocity is
    removed, so the virtual EE slides along the bound instead of leaving the arm's reach.

    Args:
        x_error: (6,) X_error [m, rad] (position, rotation vector), base axes.
        twist_ee_rel: (6,) desired relative EE twist [m/s, rad/s], base axes.
        max_offset_m: radius of the position ball [m].
        max_angle_rad: largest rotation angle [rad].

    Returns:
        The :class:`BoundedOffset`.
    """
    x = _vec("x_error", x_error, 6)
    v = _vec("twist_ee_rel", twist_ee_rel, 6)
    p, vp, a1 = _bound_ball(x[:3], v[:3], max_offset_m)
    r, vr, a2 = _bound_ball(x[3:], v[3:], max_angle_rad)
    return BoundedOffset(np.concatenate([p, r]), np.concatenate([vp, vr]), a1 or a2)


# --------------------------------------------------------------------------------------------------
# the stateful wrapper the controller keeps
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LimitedCommand:
    """One limited command of base and arm.

    Attributes:
        twist_base: (3,) [m/s, m/s, rad/s] cmd_vel in ``base_link``.
        joint_velocities_radps: (6,) [rad/s].
        base: the base's :class:`LimitedVector` (None for a controlled-stop step).
        arm: the arm's :class:`LimitedVector` (None for a controlled-stop step).
    """

    twist_base: FloatArray
    joint_velocities_radps: FloatArray
    base: LimitedVector | None = None
    arm: LimitedVector | None = None


class CommandLimiter:
    """Remembers the previous command and limits the next one against it (or stops from it).

    Args:
        limits: Ridgeback and UR10 limits.
        margin_rad: joint position margin of the speed caps [rad].
    """

    def __init__(self, limits: LimitsParams, margin_rad: float = IKParams.limit_margin_rad) -> None:
        self.limits = limits
        self.margin_rad = float(margin_rad)
        self._twist = np.zeros(3)
        self._qdot = np.zeros(6)

    @property
    def previous_twist(self) -> FloatArray:
        """(3,) the last base command (zero at start) [m/s, m/s, rad/s]."""
        return self._twist.copy()

    @property
    def previous_joint_velocities(self) -> FloatArray:
        """(6,) the last arm command (zero at start) [rad/s]."""
        return self._qdot.copy()

    def reset(self, twist_base: ArrayLike | None = None, joint_velocities: ArrayLike | None = None) -> None:
        """Set the previous command (default: at rest)."""
        self._twist = np.zeros(3) if twist_base is None else _vec("twist_base", twist_base, 3).copy()
        self._qdot = (np.zeros(6) if joint_velocities is None
                      else _vec("joint_velocities", joint_velocities, 6).copy())

    def limit(self, twist_base: ArrayLike, joint_velocities: ArrayLike, q_arm: ArrayLike, dt_s: float,
              J_tool: ArrayLike | None = None) -> LimitedCommand:
        """Limit a desired command against the previous one and remember the result.

        Args:
            twist_base: (3,) desired cmd_vel [m/s, m/s, rad/s].
            joint_velocities: (6,) desired joint rates [rad/s].
            q_arm: (6,) measured joint positions [rad].
            dt_s: time since the previous command [s].
            J_tool: arm Jacobian of the tool point, see :func:`limit_joint_velocities`.

        Returns:
            The :class:`LimitedCommand`.
        """
        base = limit_base_twist(twist_base, self._twist, dt_s, self.limits)
        arm = limit_joint_velocities(joint_velocities, self._qdot, q_arm, dt_s, self.limits, J_tool,
                                     self.margin_rad)
        self._twist = base.value.copy()
        self._qdot = arm.value.copy()
        return LimitedCommand(base.value, arm.value, base, arm)

    def stop(self, dt_s: float) -> LimitedCommand:
        """One controlled-stop step from the previous command (decelerate at the limits, then hold)."""
        self._twist = controlled_stop_twist(self._twist, dt_s, self.limits)
        self._qdot = controlled_stop_joints(self._qdot, dt_s, self.limits)
        return LimitedCommand(self._twist.copy(), self._qdot.copy())
