"""Whole-body task-priority IK with damping and limits (thesis 6.17–6.23, SPEC §5.5).

Velocities are solved in base-aligned coordinates ``u = (vx, vy, wz, q1dot..q6dot)``: the base twist
in ``base_link`` (cmd_vel) followed by the arm joint rates. They relate to the odom-aligned
generalised velocity of :mod:`loadshare.kinematics` by ``qdot = blockdiag(R(yaw), 1, I₆) u``, and
the secondary Jacobian is the whole-body Jacobian in ``base_link`` axes
(:meth:`RobotModel.whole_body_jacobian_base`), so the primary Jacobian is exactly ``J1 = [I₃ 0]``.

Damping law (damped least squares, Nakamura & Hanafusa; applied per singular value as in selective
damping): with J = U diag(σᵢ) Vᵀ, ``J⁺ = V diag(σᵢ / (σᵢ² + λᵢ²)) Uᵀ`` where ``λᵢ² = 0`` for
σᵢ ≥ ε and ``λᵢ² = (1 − (σᵢ/ε)²) λ_max²`` below, with ε = ``IKParams.dls_threshold`` and
λ_max = ``IKParams.dls_damping``. Away from singularities (σ_min ≥ ε) the inverse is exact; near one
only the collapsing directions are damped, and their gain stays below about 1/(2 λ_max). Damping per
singular value (rather than one λ from σ_min) keeps the well-conditioned directions exact and does
not damp a projected Jacobian J2 N1 merely because the projection removed some of its rank.

Joint position limits (an SNS-style clamp): within ``limit_margin_rad`` = m of a limit, the speed
toward that limit is capped at ``joint_speed · d / (m − d)`` (d the distance to the limit): zero at
the limit, unbounded at the edge of the margin, so the clamp switches on continuously. A joint whose
solution exceeds its cap is held at the cap, its contribution is moved to the right-hand side of
the secondary task and the remaining joints are re-solved; this repeats until no joint exceeds its
cap. The secondary task then degrades (least squares over the free joints); the primary does not.
Where redundancy remains after both tasks (not on the Thing: 3 + 6 task rows for 9 DOF), joints
inside the margin are also pushed away from their limits in the null space of both tasks with
``limit_avoidance_gain``.

Speed limits: one direction-preserving factor ``scale`` ≤ 1 on the whole 9-vector u (never
per-axis clipping), so that every arm joint, the planar base speed and the yaw rate are within
:class:`LimitsParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.arrays import finite_vector as _vector
from loadshare.errors import InputError
from loadshare.kinematics import RobotModel
from loadshare.params import IKParams, LimitsParams

FloatArray = NDArray[np.float64]

# Right-hand sides beyond this magnitude [m/s, rad/s] are scaled down (direction-preserving) before
# solving, so that every product stays finite for any finite input.
_RHS_MAGNITUDE_MAX = 1e6


def _dls_gain(s: FloatArray, damping: float, threshold: float) -> tuple[FloatArray, float]:
    """Per-singular-value gains σᵢ / (σᵢ² + λᵢ²) of the damping law, and σ_min."""
    sigma_min = float(s[-1]) if s.size else 0.0
    if sigma_min >= threshold and sigma_min > 0.0:
        return 1.0 / s, sigma_min  # the common case: no damping, the exact inverse
    lam2 = np.zeros_like(s)
    if threshold > 0.0:
        lam2 = damping * damping * np.maximum(0.0, 1.0 - (s / threshold) ** 2)
    denom = s * s + lam2
    # Undamped zero singular values are dropped, as numpy.linalg.pinv does.
    cutoff = max(1e-15, 1e-12 * (float(s[0]) if s.size else 0.0)) ** 2
    return np.divide(s, denom, out=np.zeros_like(s), where=denom > cutoff), sigma_min


def damped_pseudoinverse(
    J: FloatArray, damping: float, threshold: float
) -> tuple[FloatArray, float]:
    """Damped least-squares inverse of ``J`` with damping only near singularity.

    Implements the DLS inverse used for (6.21): each singular value σᵢ < ε is damped with
    λᵢ² = (1 − (σᵢ/ε)²) λ_max²; the others are inverted exactly.

    Args:
        J: (m, n) matrix.
        damping: λ_max ≥ 0, the damping reached at σ_min = 0.
        threshold: ε ≥ 0, the smallest singular value below which damping starts.

    Returns:
        (J⁺ (n, m), σ_min) with σ_min the smallest of the min(m, n) singular values.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    gain, sigma_min = _dls_gain(s, damping, threshold)
    return (Vt.T * gain) @ U.T, sigma_min


def task_priority(
    J1: ArrayLike,
    xdot1: ArrayLike,
    J2: ArrayLike,
    xdot2: ArrayLike,
    damping: float,
    threshold: float = IKParams.dls_threshold,
) -> FloatArray:
    """Two-task priority solution q̇ = J1⁺ẋ1 + (J2 N1)⁺ (ẋ2 − J2 J1⁺ ẋ1), N1 = I − J1⁺J1.

    Implements the standard (Nakamura) form of (6.21) as SPEC §5.5 prescribes, with both inverses
    damped by :func:`damped_pseudoinverse`. The secondary term lies in the row space of J2 N1, which
    is inside the range of N1, so it never changes J1 q̇.

    Args:
        J1: (m1, n) primary Jacobian.
        xdot1: (m1,) primary task velocity.
        J2: (m2, n) secondary Jacobian.
        xdot2: (m2,) secondary task velocity.
        damping: λ_max of the damping law.
        threshold: ε of the damping law.

    Returns:
        (n,) q̇.
    """
    J1_arr = np.asarray(J1, dtype=float)
    J2_arr = np.asarray(J2, dtype=float)
    J1_pinv, _ = damped_pseudoinverse(J1_arr, damping, threshold)
    N1 = np.eye(J1_arr.shape[1]) - J1_pinv @ J1_arr
    qdot1 = J1_pinv @ np.asarray(xdot1, dtype=float)
    J2N1_pinv, _ = damped_pseudoinverse(J2_arr @ N1, damping, threshold)
    return np.asarray(qdot1 + J2N1_pinv @ (np.asarray(xdot2, dtype=float) - J2_arr @ qdot1))


@dataclass(frozen=True)
class IKResult:
    """One IK solution (SPEC §5.5).

    Attributes:
        twist_base: (3,) base command in ``base_link``: vx [m/s], vy [m/s], wz [rad/s] (cmd_vel).
        joint_velocities_radps: (6,) arm joint rates [rad/s].
        joint_positions_target_rad: (6,) q_arm + dt · joint rates, within the joint limits [rad].
        scale: direction-preserving factor applied to the whole solution for the speed limits
            (1 = none).
        sigma_min: smallest singular value of the secondary Jacobian in the primary's null space
            (J2 N1) at this configuration; small near a singularity.
        clamped_joints: indices (0–5) of arm joints held at their position-limit cap.
    """

    twist_base: FloatArray
    joint_velocities_radps: FloatArray
    joint_positions_target_rad: FloatArray
    scale: float
    sigma_min: float
    clamped_joints: tuple[int, ...] = ()


class TaskPriorityIK:
    """Whole-body velocity IK: primary base twist, secondary absolute grasp twist (6.17–6.23)."""

    def __init__(
        self, model: RobotModel, params: IKParams, limits: LimitsParams, frame: str = "grasp"
    ) -> None:
        self.model = model
        self.params = params
        self.limits = limits
        self.frame = frame
        model.frame_id(frame)  # fail early on an unknown frame
        self._joint_speed = np.array(limits.joint_speed_radps)
        self._lower = np.array(limits.joint_lower_rad)
        self._upper = np.array(limits.joint_upper_rad)

    def solve(
        self,
        q: ArrayLike,
        twist_base_des: ArrayLike,
        twist_ee_rel_des: ArrayLike,
        dt_s: float,
        pose_error_base: ArrayLike | None = None,
    ) -> IKResult:
        """Base twist and arm joint rates that realise the desired base and grasp motion.

        Implements (6.17)–(6.23) in the standard task-priority form (SPEC §5.5): the primary task
        is the base twist (J1 = [I₃ 0]); the secondary is the absolute grasp twist in ``base_link``
        axes, ẋ2 = (v + ω × r, ω) + twist_ee_rel_des + ee_position_gain · pose_error_base, with
        (v, ω) the desired base twist and r the grasp position in ``base_link``.

        Args:
            q: (9,) whole-body configuration (x, y, yaw, q1..q6); only the arm part matters, the
                solution in base-aligned coordinates does not depend on the base pose.
            twist_base_des: (3,) desired base twist in ``base_link``: vx, vy [m/s], wz [rad/s].
            twist_ee_rel_des: (6,) desired grasp twist relative to the base, ``base_link`` axes
                (from (6.4)).
            dt_s: control period [s] used to integrate the joint position targets (> 0).
            pose_error_base: (6,) desired minus measured grasp pose relative to the base (position
                [m], rotation vector [rad], ``base_link`` axes); ``None``: no correction.

        Returns:
            The :class:`IKResult`.

        Raises:
            InputError: a non-finite or wrongly shaped input, or dt_s ≤ 0.
        """
        q_arm = _vector("q", q, 9)[3:]
        xdot1 = _vector("twist_base_des", twist_base_des, 3)
        rhs = _vector("twist_ee_rel_des", twist_ee_rel_des, 6)
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0.0):
            raise InputError(f"dt_s = {dt_s!r}: must be a finite number > 0")
        if pose_error_base is not None:
            error = _vector("pose_error_base", pose_error_base, 6)
            rhs = rhs + self.params.ee_position_gain * error
        J_arm = self.model.whole_body_jacobian_base(q_arm, self.frame)[:, 3:]
        # task_priority with J1 = [I₃ 0] and J2 = [J2_base J_arm]: J1⁺ = J1ᵀ, N1 = diag(0₃, I₆),
        # so q̇ = (ẋ1, J_arm⁺ (ẋ2 − J2_base ẋ1)), and J2 N1 has the singular values of J_arm. Since
        # J2_base ẋ1 is the desired base twist carried to the grasp point, ẋ2 − J2_base ẋ1 is the
        # relative twist plus the pose correction. Same maths as task_priority, one 6×6 SVD.
        magnitude = max(float(np.abs(xdot1).max()), float(np.abs(rhs).max()))
        pre_scale = 1.0 if magnitude <= _RHS_MAGNITUDE_MAX else _RHS_MAGNITUDE_MAX / magnitude
        if pre_scale < 1.0:
            xdot1 = xdot1 * pre_scale
            rhs = rhs * pre_scale
        qdot_arm, sigma_min, clamped = self._solve_arm(J_arm, rhs, q_arm)

        ratio = float((np.abs(qdot_arm) / self._joint_speed).max())
        ratio = max(
            ratio,
            math.hypot(xdot1[0], xdot1[1]) / self.limits.base_speed_mps,
            abs(xdot1[2]) / self.limits.base_yaw_rate_radps,
        )
        scale = 1.0 if ratio <= 1.0 else 1.0 / ratio
        if scale < 1.0:
            xdot1 = xdot1 * scale
            qdot_arm = qdot_arm * scale
        target = np.clip(q_arm + dt_s * qdot_arm, self._lower, self._upper)
        return IKResult(
            twist_base=xdot1.copy(),
            joint_velocities_radps=qdot_arm,
            joint_positions_target_rad=target,
            scale=scale * pre_scale,
            sigma_min=sigma_min,
            clamped_joints=clamped,
        )

    def _solve_arm(
        self, J_arm: FloatArray, rhs: FloatArray, q_arm: FloatArray
    ) -> tuple[FloatArray, float, tuple[int, ...]]:
        """Arm rates of the secondary task, with joints beyond their position-limit cap held.

        Returns:
            (arm rates (6,) [rad/s], σ_min of the unclamped arm block, indices of held joints).
        """
        p = self.params
        U, s, Vt = np.linalg.svd(J_arm)
        gain, sigma_min = _dls_gain(s, p.dls_damping, p.dls_threshold)
        qdot = Vt.T @ (gain * (U.T @ rhs))
        dist_up = self._upper - q_arm
        dist_down = q_arm - self._lower
        margin = p.limit_margin_rad
        if min(float(dist_up.min()), float(dist_down.min())) >= margin:
            return qdot, sigma_min, ()  # the common case: no joint near a limit

        cap_up, cap_down = self._speed_caps(dist_up, dist_down, margin)
        held = np.zeros(6, dtype=bool)
        held_rate = np.zeros(6)
        for _ in range(6):  # each pass holds at least one more joint, or ends
            over = ~held & ((qdot > cap_up) | (qdot < cap_down))
            if not over.any():
                break
            held |= over
            held_rate[over] = np.clip(qdot[over], cap_down[over], cap_up[over])
            U, s, Vt = np.linalg.svd(np.where(held, 0.0, J_arm))
            gain, _ = _dls_gain(s, p.dls_damping, p.dls_threshold)
            qdot = Vt.T @ (gain * (U.T @ (rhs - J_arm[:, held] @ held_rate[held])))
            qdot[held] = held_rate[held]

        # Push away from limits in the null space of both tasks (zero unless redundancy remains).
        inside_down = np.maximum(0.0, margin - dist_down)
        inside_up = np.maximum(0.0, margin - dist_up)
        z = np.where(held, 0.0, p.limit_avoidance_gain * (inside_down - inside_up))
        if z.any():
            push = z - Vt.T @ (gain * s * (Vt @ z))
            push[held] = 0.0
            # Shorten the push (never reverse it) so that every joint stays within its cap.
            room = np.where(push > 0.0, cap_up - qdot, cap_down - qdot)
            moving = np.abs(push) > 1e-12
            if moving.any():
                alpha = float(np.clip((room[moving] / push[moving]).min(), 0.0, 1.0))
                qdot = qdot + alpha * push
        return qdot, sigma_min, tuple(int(i) for i in np.flatnonzero(held))

    def _speed_caps(
        self, dist_up: FloatArray, dist_down: FloatArray, margin: float
    ) -> tuple[FloatArray, FloatArray]:
        """Largest rates toward the upper (≥ 0) and lower (≤ 0) limits [rad/s]; inf off margin."""
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(dist_up < margin, np.maximum(dist_up, 0.0) / (margin - dist_up), np.inf)
            down = np.where(
                dist_down < margin, np.maximum(dist_down, 0.0) / (margin - dist_down), np.inf
            )
        return self._joint_speed * up, -self._joint_speed * down
