"""Whole-body task-priority IK with damping and limits (thesis 6.17–6.23, docs/spec.md §5.5).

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
toward that limit is capped at ``joint_speed · clip(d / m, 0, 1)`` (d the distance to the limit;
:func:`loadshare.joint_limits.speed_fraction_toward_limit`, the limiter's cap too): zero at the limit, the
full joint speed at the edge of the margin, so the clamp switches on continuously. A joint whose
solution exceeds its cap is held at the cap, its contribution is moved to the right-hand side of
the secondary task and the remaining joints are re-solved; this repeats until no joint exceeds its
cap. The secondary task then degrades (least squares over the free joints); the primary does not.
Where redundancy remains after both tasks (not on the Thing: 3 + 6 task rows for 9 DOF), joints
inside the margin are also pushed away from their limits in the null space of both tasks with
``limit_avoidance_gain``.

Speed limits: one direction-preserving factor ``scale`` ≤ 1 on the whole 9-vector u (never
per-axis clipping), so that every arm joint, the planar base speed and the yaw rate are within
:class:`LimitsParams`.

The arm solve, the speed scale and the joint targets are one compiled kernel
(:func:`loadshare._ik_kernels.arm_command`, numba) called once per :meth:`TaskPriorityIK.solve` after
validation; it calls the same LAPACK SVD and BLAS products as numpy, in numpy's memory order, so it
reproduces the vectorised form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare._ik_kernels import arm_command
from loadshare.arrays import FloatArray, all_finite
from loadshare.arrays import finite_vector as _vector
from loadshare.errors import InputError
from loadshare.kinematics import RobotModel
from loadshare.params import IKParams, LimitsParams

# Right-hand sides beyond this magnitude [m/s, rad/s] are scaled down (direction-preserving) before
# solving, so that every product stays finite for any finite input.
_RHS_MAGNITUDE_MAX = 1e6


@dataclass(frozen=True)
class IKResult:
    """One IK solution (docs/spec.md §5.5).

    Attributes:
        twist_base: (3,) base command in ``base_link``: vx [m/s], vy [m/s], wz [rad/s] (cmd_vel).
        joint_velocities_radps: (6,) arm joint rates [rad/s].
        joint_positions_target_rad: (6,) q_arm + dt · joint rates, within the joint limits [rad].
        scale: direction-preserving factor applied to the whole solution for the speed limits
            (1 = none).
        sigma_min: smallest singular value of the secondary Jacobian in the primary's null space
            (J2 N1) at this configuration; small near a singularity.
        clamped_joints: indices (0–5) of arm joints held at their position-limit cap.
        jacobian_base: (6, 9) the whole-body Jacobian of the IK frame in ``base_link`` axes it
            solved with (:meth:`RobotModel.whole_body_jacobian_base`; columns 3–8 are the arm's),
            for callers that need it at the same configuration (None when not computed).
    """

    twist_base: FloatArray
    joint_velocities_radps: FloatArray
    joint_positions_target_rad: FloatArray
    scale: float
    sigma_min: float
    clamped_joints: tuple[int, ...] = ()
    jacobian_base: FloatArray | None = None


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

        Implements (6.17)–(6.23) in the standard task-priority form (docs/spec.md §5.5): the primary task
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
        error = None if pose_error_base is None else _vector("pose_error_base", pose_error_base, 6)
        return self.solve_checked(q_arm, xdot1, rhs, float(dt_s), error)

    def solve_checked(
        self,
        q_arm: FloatArray,
        twist_base_des: FloatArray,
        twist_ee_rel_des: FloatArray,
        dt_s: float,
        pose_error_base: FloatArray | None,
    ) -> IKResult:
        """:meth:`solve` for inputs already in the form it checks them into: ``q_arm`` (6,),
        ``twist_base_des`` (3,), ``twist_ee_rel_des`` and ``pose_error_base`` (6,) (or None)
        finite float64 arrays, ``dt_s`` a finite float > 0. The controller's hot path (it builds
        them so each cycle, and the command limiter after the IK checks what reaches the motors);
        nothing is checked again, so anything else is undefined here: call :meth:`solve`."""
        xdot1, rhs, error = twist_base_des, twist_ee_rel_des, pose_error_base
        if error is not None:
            gain = self.params.ee_position_gain
            # in Python floats: an overflow is inf without numpy's errstate (the same IEEE sums)
            total = np.array([r + gain * e for r, e in zip(rhs.tolist(), error.tolist(), strict=True)])
            if not all_finite(total):
                # finite inputs near the float range overflowed: scale every input down first
                # (directions kept), then add; the pre-scale below brings it to its bound anyway
                big = max(float(np.abs(v).max()) for v in (xdot1, rhs, error))
                f = _RHS_MAGNITUDE_MAX / big
                xdot1, total = xdot1 * f, rhs * f + gain * (error * f)
            rhs = total
        J = self.model.whole_body_jacobian_base(q_arm, self.frame)
        # (6.21) with J1 = [I₃ 0] and J2 = [J2_base J_arm]: J1⁺ = J1ᵀ, (6.23) N1 = diag(0₃, I₆)
        # (so (6.22) J1 N1 = 0 exactly),
        # so q̇ = (ẋ1, J_arm⁺ (ẋ2 − J2_base ẋ1)), and J2 N1 has the singular values of J_arm. Since
        # J2_base ẋ1 is the desired base twist carried to the grasp point, ẋ2 − J2_base ẋ1 is the
        # relative twist plus the pose correction. Same maths as the generic form (tests/reference/
        # ik_reference.py task_priority), one 6×6 SVD.
        vx, vy, wz = xdot1.tolist()
        magnitude = max(abs(vx), abs(vy), abs(wz), *map(abs, rhs.tolist()))
        pre_scale = 1.0 if magnitude <= _RHS_MAGNITUDE_MAX else _RHS_MAGNITUDE_MAX / magnitude
        if pre_scale < 1.0:
            vx, vy, wz = vx * pre_scale, vy * pre_scale, wz * pre_scale
            rhs = rhs * pre_scale
        limits, p = self.limits, self.params
        base_ratio = max(
            math.hypot(vx, vy) / limits.base_speed_mps, abs(wz) / limits.base_yaw_rate_radps
        )
        qdot_arm, target, clamped, sigma_min, scale = arm_command(
            J,
            rhs,
            q_arm,
            self._joint_speed,
            self._lower,
            self._upper,
            p.dls_damping,
            p.dls_threshold,
            p.limit_margin_rad,
            p.limit_avoidance_gain,
            base_ratio,
            dt_s,
        )
        if scale < 1.0:
            vx, vy, wz = vx * scale, vy * scale, wz * scale
        return IKResult(
            twist_base=np.array([vx, vy, wz]),
            joint_velocities_radps=qdot_arm,
            joint_positions_target_rad=target,
            scale=scale * pre_scale,
            sigma_min=sigma_min,
            clamped_joints=tuple(clamped.tolist()),
            jacobian_base=J,
        )
