"""Test-only references of :mod:`loadshare.ik`.

* :func:`damped_pseudoinverse` and :func:`task_priority`, the damped pseudoinverse and the generic
  two-task priority solution, formerly in ``loadshare.ik`` (the IK itself solves the special case
  J1 = [I₃ 0] with one 6×6 SVD; the tests check it against this general form).
* :func:`reference_solve`: :meth:`loadshare.ik.TaskPriorityIK.solve` as it was before the arm
  solve was compiled (numpy on 3-, 6- and 6×6-arrays, one call per operation), together with its
  helpers ``_solve_arm``, ``_speed_caps`` and ``_dls_gain``, copied unchanged except that the
  instance attributes are read from the IK object and the position-limit cap is the one issue 15
  chose (``loadshare.joint_limits``); ``tests/test_ik_kernels.py`` compares the compiled solve
  with it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from loadshare._ik_kernels import dls_gains
from loadshare.arrays import FloatArray, finite_vector
from loadshare.errors import InputError
from loadshare.ik import IKResult, TaskPriorityIK
from loadshare.params import IKParams

RHS_MAGNITUDE_MAX = 1e6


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
    gain, sigma_min = dls_gains(s, float(damping), float(threshold))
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

    Implements the standard (Nakamura) form of (6.21) as docs/spec.md §5.5 prescribes, with both inverses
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


# --------------------------------------------------------------------------------------------------
# the numpy implementation of TaskPriorityIK.solve before compilation
# --------------------------------------------------------------------------------------------------
def reference_dls_gain(s: FloatArray, damping: float, threshold: float) -> tuple[FloatArray, float]:
    """Per-singular-value gains σᵢ / (σᵢ² + λᵢ²) of the damping law, and σ_min."""
    sigma_min = float(s[-1]) if s.size else 0.0
    if sigma_min >= threshold and sigma_min > 0.0:
        return 1.0 / s, sigma_min
    lam2 = np.zeros_like(s)
    if threshold > 0.0:
        lam2 = damping * damping * np.maximum(0.0, 1.0 - (s / threshold) ** 2)
    denom = s * s + lam2
    cutoff = max(1e-15, 1e-12 * (float(s[0]) if s.size else 0.0)) ** 2
    return np.divide(s, denom, out=np.zeros_like(s), where=denom > cutoff), sigma_min


def reference_damped_pseudoinverse(
    J: FloatArray, damping: float, threshold: float
) -> tuple[FloatArray, float]:
    """J⁺ of the damping law and σ_min."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    gain, sigma_min = reference_dls_gain(s, damping, threshold)
    return (Vt.T * gain) @ U.T, sigma_min


def reference_speed_caps(
    ik: TaskPriorityIK, dist_up: FloatArray, dist_down: FloatArray, margin: float
) -> tuple[FloatArray, FloatArray]:
    """Largest rates toward the upper (≥ 0) and lower (≤ 0) limits [rad/s]; inf off margin."""
    joint_speed = np.array(ik.limits.joint_speed_radps)
    # issue 15: joint_speed · clip(d / m, 0, 1) (it was joint_speed · d / (m − d), see joint_limits.py)
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(dist_up < margin, np.clip(dist_up / margin, 0.0, 1.0), np.inf)
        down = np.where(dist_down < margin, np.clip(dist_down / margin, 0.0, 1.0), np.inf)
    return joint_speed * up, -joint_speed * down


def reference_solve_arm(
    ik: TaskPriorityIK, J_arm: FloatArray, rhs: FloatArray, q_arm: FloatArray
) -> tuple[FloatArray, float, tuple[int, ...]]:
    """Arm rates of the secondary task, with joints beyond their position-limit cap held."""
    p = ik.params
    lower, upper = np.array(ik.limits.joint_lower_rad), np.array(ik.limits.joint_upper_rad)
    U, s, Vt = np.linalg.svd(J_arm)
    gain, sigma_min = reference_dls_gain(s, p.dls_damping, p.dls_threshold)
    qdot = Vt.T @ (gain * (U.T @ rhs))
    dist_up = upper - q_arm
    dist_down = q_arm - lower
    margin = p.limit_margin_rad
    if min(float(dist_up.min()), float(dist_down.min())) >= margin:
        return qdot, sigma_min, ()

    cap_up, cap_down = reference_speed_caps(ik, dist_up, dist_down, margin)
    held = np.zeros(6, dtype=bool)
    held_rate = np.zeros(6)
    for _ in range(6):
        over = ~held & ((qdot > cap_up) | (qdot < cap_down))
        if not over.any():
            break
        held |= over
        held_rate[over] = np.clip(qdot[over], cap_down[over], cap_up[over])
        U, s, Vt = np.linalg.svd(np.where(held, 0.0, J_arm))
        gain, _ = reference_dls_gain(s, p.dls_damping, p.dls_threshold)
        qdot = Vt.T @ (gain * (U.T @ (rhs - J_arm[:, held] @ held_rate[held])))
        qdot[held] = held_rate[held]

    inside_down = np.maximum(0.0, margin - dist_down)
    inside_up = np.maximum(0.0, margin - dist_up)
    z = np.where(held, 0.0, p.limit_avoidance_gain * (inside_down - inside_up))
    if z.any():
        push = z - Vt.T @ (gain * s * (Vt @ z))
        push[held] = 0.0
        room = np.where(push > 0.0, cap_up - qdot, cap_down - qdot)
        moving = np.abs(push) > 1e-12
        if moving.any():
            alpha = float(np.clip((room[moving] / push[moving]).min(), 0.0, 1.0))
            qdot = qdot + alpha * push
    return qdot, sigma_min, tuple(int(i) for i in np.flatnonzero(held))


def reference_solve(
    ik: TaskPriorityIK,
    q: ArrayLike,
    twist_base_des: ArrayLike,
    twist_ee_rel_des: ArrayLike,
    dt_s: float,
    pose_error_base: ArrayLike | None = None,
) -> IKResult:
    """TaskPriorityIK.solve before compilation."""
    q_arm = finite_vector("q", q, 9)[3:]
    xdot1 = finite_vector("twist_base_des", twist_base_des, 3)
    rhs = finite_vector("twist_ee_rel_des", twist_ee_rel_des, 6)
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0.0):
        raise InputError(f"dt_s = {dt_s!r}: must be a finite number > 0")
    if pose_error_base is not None:
        error = finite_vector("pose_error_base", pose_error_base, 6)
        rhs = rhs + ik.params.ee_position_gain * error
    J_arm = ik.model.whole_body_jacobian_base(q_arm, ik.frame)[:, 3:]
    magnitude = max(float(np.abs(xdot1).max()), float(np.abs(rhs).max()))
    pre_scale = 1.0 if magnitude <= RHS_MAGNITUDE_MAX else RHS_MAGNITUDE_MAX / magnitude
    if pre_scale < 1.0:
        xdot1 = xdot1 * pre_scale
        rhs = rhs * pre_scale
    qdot_arm, sigma_min, clamped = reference_solve_arm(ik, J_arm, rhs, q_arm)

    ratio = float((np.abs(qdot_arm) / np.array(ik.limits.joint_speed_radps)).max())
    ratio = max(
        ratio,
        math.hypot(xdot1[0], xdot1[1]) / ik.limits.base_speed_mps,
        abs(xdot1[2]) / ik.limits.base_yaw_rate_radps,
    )
    scale = 1.0 if ratio <= 1.0 else 1.0 / ratio
    if scale < 1.0:
        xdot1 = xdot1 * scale
        qdot_arm = qdot_arm * scale
    target = np.clip(
        q_arm + dt_s * qdot_arm,
        np.array(ik.limits.joint_lower_rad),
        np.array(ik.limits.joint_upper_rad),
    )
    return IKResult(
        twist_base=xdot1.copy(),
        joint_velocities_radps=qdot_arm,
        joint_positions_target_rad=target,
        scale=scale * pre_scale,
        sigma_min=sigma_min,
        clamped_joints=clamped,
    )
