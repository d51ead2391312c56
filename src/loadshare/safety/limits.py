"""Limits on every command by direction-preserving scaling, the controlled stop, the EE offset bound.

Each command vector gets one scale factor, never per-axis clipping (issue 5 item 2): the base twist
(vx, vy, wz) is one vector, the arm joint rates (q1dot..q6dot) another. They are scaled separately,
so that an arm limit never weakens the braking the safety filter asks of the base.

Order, and why:

1. **Speed-type limits** scale the vector toward zero: base linear speed ``|(vx, vy)|`` and yaw rate;
   joint speeds, tool speed ``|J_lin q̇|`` (the arm's own tool speed, as the UR safety system
   measures it) and the joint position margins (speed toward a limit at most
   ``joint_speed · clip(distance / margin, 0, 1)``, :func:`loadshare.joint_limits.speed_fraction_toward_limit`,
   the cap the IK uses).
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

Cost: this runs every control step on 3- and 6-vectors, where each numpy call costs more than its
arithmetic. The base twist is limited in Python floats, the arm rates in one compiled kernel
(:func:`_limit_arm`, numba), both in the order of the original numpy formulation: the results are
its own bit for bit, except where the tool speed ``|J_lin q̇|`` enters (the kernel sums in index
order, numpy's BLAS with fused multiply-adds; a difference of a few ulp). The workspace bound keeps
numpy's norms. Public inputs are checked; the previous command, the limiter's own output, is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare.arrays import all_finite, finite_vector
from loadshare.errors import InputError
from loadshare.io_types import FloatArray
from loadshare.params import IKParams, LimitsParams
from loadshare.safety._limits_kernels import (
    STOP_ROUNDING,
    base_accel_scale_of,
    base_speed_scale_of,
    bounded_ee_offset,
    limit_arm,
    limit_base_floats,
    limited_base,
    speed_caps,
    stop_joints,
)

_FLOAT64 = np.dtype(np.float64)

Floats = Sequence[float] | FloatArray  # a 3- or 6-vector, as Python floats or as an array


def _dt(dt_s: float) -> float:
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not math.isfinite(dt_s):
        raise InputError(f"dt_s = {dt_s!r}: must be a finite number of seconds")
    return max(float(dt_s), 0.0)


def _floats(name: str, value: ArrayLike, length: int) -> tuple[FloatArray, list[float]]:
    """:func:`loadshare.arrays.finite_vector` of ``value`` and its elements as Python floats.

    A float64 vector of the right shape (what the control cycle passes) is checked in one pass over
    its elements; anything else, or a non-finite element, goes through ``finite_vector`` (same errors).
    """
    if type(value) is np.ndarray and value.dtype == _FLOAT64 and value.shape == (length,):
        elements: list[float] = value.tolist()
        if all(map(math.isfinite, elements)):
            return value, elements
    out = finite_vector(name, value, length)
    return out, out.tolist()


# --------------------------------------------------------------------------------------------------
# base twist
# --------------------------------------------------------------------------------------------------
def base_speed_scale(twist_base: Floats, limits: LimitsParams) -> float:
    """Factor bringing the base twist within the linear-speed and yaw-rate limits (compiled, with
    CPython's ``math.hypot``: :mod:`loadshare._exact_math_kernels`)."""
    return base_speed_scale_of(float(twist_base[0]), float(twist_base[1]), float(twist_base[2]),
                               limits.base_speed_mps, limits.base_yaw_rate_radps)


def base_accel_scale(change: Floats, dt_s: float, limits: LimitsParams) -> float:
    """Factor bringing a change of the base twist over ``dt_s`` within the acceleration limits."""
    return base_accel_scale_of(float(change[0]), float(change[1]), float(change[2]), float(dt_s),
                               limits.base_accel_mps2, limits.base_yaw_accel_radps2)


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
    _, u = _floats("twist_base", twist_base, 3)
    _, prev = _floats("twist_prev", twist_prev, 3)
    return _limit_base(u, prev, _dt(dt_s), limits)


def _limit_base(u: Sequence[float], prev: Sequence[float], dt: float,
                limits: LimitsParams) -> LimitedVector:
    """:func:`limit_base_twist` of checked floats (``dt`` ≥ 0)."""
    value, s_v, s_a, s_p = _limit_base_floats(u, prev, dt, limits)
    return LimitedVector(np.array(value), s_v, s_a, s_p < 1.0)


def limited_base_twist(twist_base: FloatArray, twist_prev: FloatArray, dt_s: float,
                       limits: LimitsParams) -> FloatArray:
    """``limit_base_twist(...).value`` of two finite float64 (3,) vectors and ``dt_s`` ≥ 0, without
    the checks and the :class:`LimitedVector` (the safety filter's hot path; compiled, the
    floats of :func:`_limit_base_floats` to the bit)."""
    return limited_base(twist_base, twist_prev, dt_s, limits.base_speed_mps,
                        limits.base_yaw_rate_radps, limits.base_accel_mps2,
                        limits.base_yaw_accel_radps2)


def _limit_base_floats(u: Sequence[float], prev: Sequence[float], dt: float, limits: LimitsParams
                       ) -> tuple[list[float], float, float, float]:
    """(limited twist, speed scale, acceleration scale, final speed scale) in plain floats (one
    compiled call: :func:`~loadshare.safety._limits_kernels.limit_base_floats`)."""
    x, y, z, s_v, s_a, s_p = limit_base_floats(
        float(u[0]), float(u[1]), float(u[2]), float(prev[0]), float(prev[1]), float(prev[2]),
        float(dt), limits.base_speed_mps, limits.base_yaw_rate_radps, limits.base_accel_mps2,
        limits.base_yaw_accel_radps2)
    return [x, y, z], s_v, s_a, s_p


def controlled_stop_twist(twist_prev: ArrayLike, dt_s: float, limits: LimitsParams) -> FloatArray:
    """One step of the controlled stop: decelerate the base twist toward zero at the limits.

    Args:
        twist_prev: (3,) the previous command [m/s, m/s, rad/s].
        dt_s: step [s].
        limits: Ridgeback limits.

    Returns:
        (3,) ``twist_prev · (1 − f)`` with the largest f ≤ 1 every acceleration limit allows.
    """
    _, prev = _floats("twist_prev", twist_prev, 3)
    return np.array(_stop_twist(prev, _dt(dt_s), limits))


def _stop_twist(prev: Sequence[float], dt: float, limits: LimitsParams) -> list[float]:
    f = base_accel_scale(prev, dt, limits)
    keep = 0.0 if f >= 1.0 - STOP_ROUNDING else 1.0 - f
    return [p * keep for p in prev]


# --------------------------------------------------------------------------------------------------
# arm joint rates: one compiled kernel (a dozen 6-element loops cost less there than in Python)
# --------------------------------------------------------------------------------------------------
_NO_TOOL = (0, 6)  # shape of the Jacobian rows given for "no tool-speed limit"


def _arm_limits(limits: LimitsParams) -> FloatArray:
    """(4, 6) rows joint speed [rad/s], joint acceleration [rad/s²], lower and upper limit [rad]."""
    return np.array([limits.joint_speed_radps, limits.joint_accel_radps2, limits.joint_lower_rad,
                     limits.joint_upper_rad])


def joint_speed_caps(q_arm: FloatArray, limits: LimitsParams,
                     margin_rad: float) -> tuple[FloatArray, FloatArray]:
    """Largest rates toward the upper (≥ 0) and lower (≤ 0) joint limits [rad/s].

    Within ``margin_rad`` of a limit the speed toward it falls linearly to zero at the limit
    (:func:`loadshare.joint_limits.speed_fraction_toward_limit`, the cap of :class:`loadshare.ik.TaskPriorityIK`).

    Raises:
        InputError: ``q_arm`` is not a (6,) vector (its values are not checked).
    """
    q = np.asarray(q_arm, dtype=np.float64)
    if q.shape != (6,):
        raise InputError(f"q_arm has shape {q.shape}: must be (6,)")
    return speed_caps(q, _arm_limits(limits), float(margin_rad))


def _tool_jacobian(J_tool: ArrayLike | None) -> FloatArray:
    """The linear rows of a checked tool Jacobian (no rows: no tool-speed limit)."""
    if J_tool is None:
        return np.empty(_NO_TOOL)
    J = np.asarray(J_tool, dtype=np.float64)
    if J.ndim != 2 or J.shape[1] != 6 or J.shape[0] not in (3, 6) or not all_finite(J):
        raise InputError(f"J_tool has shape {J.shape}: must be a finite (3, 6) or (6, 6) matrix")
    return J[:3]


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
    qd, _ = _floats("qdot_arm", qdot_arm, 6)
    prev, _ = _floats("qdot_prev", qdot_prev, 6)
    q, _ = _floats("q_arm", q_arm, 6)
    dt = _dt(dt_s)
    J_lin = _tool_jacobian(J_tool)
    out = np.empty(6)
    s_v, s_a, priority = limit_arm(qd, prev, q, dt, J_lin, _arm_limits(limits),
                                    limits.tool_speed_mps, float(margin_rad), out)
    return LimitedVector(out, s_v, s_a, priority)


def controlled_stop_joints(qdot_prev: ArrayLike, dt_s: float, limits: LimitsParams) -> FloatArray:
    """One step of the controlled stop of the arm: joint rates toward zero at the accel limits.

    Args:
        qdot_prev: (6,) the previous command [rad/s].
        dt_s: step [s].
        limits: UR10 limits.

    Returns:
        (6,) ``qdot_prev · (1 − f)`` with the largest f ≤ 1 every joint acceleration limit allows.
    """
    prev, _ = _floats("qdot_prev", qdot_prev, 6)
    return stop_joints(prev, np.array(limits.joint_accel_radps2), _dt(dt_s))


def joint_targets(q_arm: ArrayLike, qdot_arm: ArrayLike, dt_s: float,
                  limits: LimitsParams) -> FloatArray:
    """Joint position targets ``q + dt q̇`` clipped to the joint range [rad]."""
    _, q = _floats("q_arm", q_arm, 6)
    _, qd = _floats("qdot_arm", qdot_arm, 6)
    dt = _dt(dt_s)
    targets = []
    for p, v, lower, upper in zip(q, qd, limits.joint_lower_rad, limits.joint_upper_rad,
                                  strict=True):
        t = p + dt * v
        t = t if t > lower else lower  # numpy.clip's order, signed zeros included
        targets.append(t if t < upper else upper)
    return np.array(targets)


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
    x, _ = _floats("x_error", x_error, 6)
    v, _ = _floats("twist_ee_rel", twist_ee_rel, 6)
    # compiled (_limits_kernels.bounded_ee_offset; the numpy code before is
    # tests/reference/limits_reference.py's reference_bound_ee_offset)
    return BoundedOffset(*bounded_ee_offset(np.ascontiguousarray(x), np.ascontiguousarray(v),
                                            float(max_offset_m), float(max_angle_rad)))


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

    The previous command is the limiter's own output, kept unchecked: the base twist as Python
    floats, the joint rates as the array the compiled arm limits take.

    Args:
        limits: Ridgeback and UR10 limits.
        margin_rad: joint position margin of the speed caps [rad].
    """

    def __init__(self, limits: LimitsParams, margin_rad: float = IKParams.limit_margin_rad) -> None:
        self.limits = limits
        self.margin_rad = float(margin_rad)
        self._twist: list[float] = [0.0] * 3
        self._qdot = np.zeros(6)
        self._arm_of = limits
        self._arm = _arm_limits(limits)

    @property
    def previous_twist(self) -> FloatArray:
        """(3,) the last base command (zero at start) [m/s, m/s, rad/s]."""
        return np.array(self._twist)

    @property
    def previous_joint_velocities(self) -> FloatArray:
        """(6,) the last arm command (zero at start) [rad/s]."""
        return self._qdot.copy()

    def _arm_limits(self) -> FloatArray:
        """:func:`_arm_limits` of :attr:`limits`, rebuilt only when the limits were replaced."""
        if self.limits is not self._arm_of:
            self._arm_of, self._arm = self.limits, _arm_limits(self.limits)
        return self._arm

    def reset(self, twist_base: ArrayLike | None = None, joint_velocities: ArrayLike | None = None) -> None:
        """Set the previous command (default: at rest)."""
        self._twist = [0.0] * 3 if twist_base is None else _floats("twist_base", twist_base, 3)[1]
        self._qdot = (np.zeros(6) if joint_velocities is None
                      else finite_vector("joint_velocities", joint_velocities, 6).copy())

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
        _, u = _floats("twist_base", twist_base, 3)
        dt = _dt(dt_s)
        qd, _ = _floats("qdot_arm", joint_velocities, 6)
        q, _ = _floats("q_arm", q_arm, 6)
        J_lin = _tool_jacobian(J_tool)
        base = _limit_base(u, self._twist, dt, self.limits)
        qdot = np.empty(6)
        s_v, s_a, priority = limit_arm(qd, self._qdot, q, dt, J_lin, self._arm_limits(),
                                        self.limits.tool_speed_mps, self.margin_rad, qdot)
        arm = LimitedVector(qdot, s_v, s_a, priority)
        self._twist = base.value.tolist()
        self._qdot = qdot.copy()
        return LimitedCommand(base.value, qdot, base, arm)

    def stop(self, dt_s: float) -> LimitedCommand:
        """One controlled-stop step from the previous command (decelerate at the limits, then hold)."""
        dt = _dt(dt_s)
        self._twist = _stop_twist(self._twist, dt, self.limits)
        self._qdot = stop_joints(self._qdot, self._arm_limits()[1], dt)
        return LimitedCommand(np.array(self._twist), self._qdot.copy())
