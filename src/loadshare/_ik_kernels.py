"""Compiled (numba) kernels of :mod:`loadshare.ik`: the damping law, the arm solve with held joints,
the speed scale and the joint targets.

:func:`arm_command` is called once per :meth:`loadshare.ik.TaskPriorityIK.solve` after validation;
it calls the same LAPACK SVD and BLAS products as numpy, in numpy's memory order, so it reproduces
the vectorised form (``tests/test_ik_kernels.py``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare._joint_limits_kernels import speed_fraction_toward_limit
from loadshare.arrays import FloatArray


# Element-wise comparisons follow numpy's: np.maximum(a, b) is ``a if a > b else b`` and np.clip
# keeps NaN, so signed zeros and every branch come out as in the vectorised form.
@numba.njit(cache=True, nogil=True, error_model="numpy")
def _clip(x: float, lo: float, hi: float) -> float:  # pragma: no cover (compiled)
    """``np.clip(x, lo, hi)`` of one float (NaN stays NaN)."""
    if not (x > lo or math.isnan(x)):
        x = lo
    if not (x < hi or math.isnan(x)):
        x = hi
    return x


@numba.njit(cache=True, nogil=True, error_model="numpy")
def dls_gains(
    s: FloatArray, damping: float, threshold: float
) -> tuple[FloatArray, float]:  # pragma: no cover (compiled)
    """Per-singular-value gains σᵢ / (σᵢ² + λᵢ²) of the damping law, and σ_min.

    Args:
        s: (k,) singular values, descending.
        damping: λ_max ≥ 0.
        threshold: ε ≥ 0.

    Returns:
        ((k,) gains, σ_min = s[-1], or 0 for k = 0).
    """
    k = s.size
    sigma_min = s[k - 1] if k else 0.0
    gain = np.zeros(k)
    if sigma_min >= threshold and sigma_min > 0.0:
        for i in range(k):
            # (6.20): J⁺ = Jᵀ(JJᵀ)⁻¹ = V diag(1/σᵢ) Uᵀ, the common case: no damping, exact
            gain[i] = 1.0 / s[i]
        return gain, sigma_min
    # Undamped zero singular values are dropped, as numpy.linalg.pinv does.
    floor = 1e-12 * (s[0] if k else 0.0)
    cutoff = (floor if floor > 1e-15 else 1e-15) ** 2
    lam2_max = damping * damping
    for i in range(k):
        lam2 = 0.0
        if threshold > 0.0:
            ratio = s[i] / threshold
            rest = 1.0 - ratio * ratio
            lam2 = lam2_max * (0.0 if rest < 0.0 else rest)
        denom = s[i] * s[i] + lam2
        if denom > cutoff:
            gain[i] = s[i] / denom
    return gain, sigma_min


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _svd(A: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """``numpy.linalg.svd(A)``: U and Vt C-ordered like numpy's, so products use the same BLAS."""
    U, s, Vt = np.linalg.svd(A)
    return np.ascontiguousarray(U), s, np.ascontiguousarray(Vt)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _speed_caps(
    dist_up: FloatArray, dist_down: FloatArray, margin: float, joint_speed: FloatArray
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """Largest rates toward the upper (≥ 0) and lower (≤ 0) limits [rad/s]; inf off margin."""
    cap_up = np.empty(6)
    cap_down = np.empty(6)
    for i in range(6):
        cap_up[i], cap_down[i] = np.inf, -np.inf
        if dist_up[i] < margin:
            cap_up[i] = joint_speed[i] * speed_fraction_toward_limit(dist_up[i], margin)
        if dist_down[i] < margin:
            cap_down[i] = -joint_speed[i] * speed_fraction_toward_limit(dist_down[i], margin)
    return cap_up, cap_down


@numba.njit(cache=True, nogil=True, error_model="numpy")
def solve_arm(
    J_arm: FloatArray,
    rhs: FloatArray,
    q_arm: FloatArray,
    joint_speed: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    damping: float,
    threshold: float,
    margin: float,
    avoidance_gain: float,
) -> tuple[FloatArray, float, NDArray[np.bool_]]:  # pragma: no cover (compiled)
    """Arm rates of the secondary task, with joints beyond their position-limit cap held.

    Args:
        J_arm: (6, 6) C-ordered arm block of the secondary Jacobian.
        rhs: (6,) secondary task velocity minus the base's share.
        q_arm: (6,) arm joint positions [rad].
        joint_speed, lower, upper: (6,) speed limits [rad/s] and position limits [rad].
        damping, threshold: λ_max and ε of the damping law.
        margin: ``limit_margin_rad``; avoidance_gain: ``limit_avoidance_gain`` [1/s].

    Returns:
        (arm rates (6,) [rad/s], σ_min of the unclamped arm block, (6,) held-joint mask).
    """
    U, s, Vt = _svd(J_arm)
    gain, sigma_min = dls_gains(s, damping, threshold)
    qdot = Vt.T @ (gain * (U.T @ rhs))  # (6.19): q̇ = J⁺ ẋ (the arm block; damped near σ = 0)
    held = np.zeros(6, dtype=np.bool_)
    dist_up = upper - q_arm
    dist_down = q_arm - lower
    if min(dist_up.min(), dist_down.min()) >= margin:
        return qdot, sigma_min, held  # the common case: no joint near a limit

    cap_up, cap_down = _speed_caps(dist_up, dist_down, margin, joint_speed)
    held_rate = np.zeros(6)
    for _ in range(6):  # each pass holds at least one more joint, or ends
        n_over = 0
        for i in range(6):
            if not held[i] and (qdot[i] > cap_up[i] or qdot[i] < cap_down[i]):
                held[i] = True
                held_rate[i] = _clip(qdot[i], cap_down[i], cap_up[i])
                n_over += 1
        if n_over == 0:
            break
        # The held joints' columns leave the matrix; their rates move to the right-hand side.
        # J_held is column-major like numpy's J_arm[:, held], so its product runs the same BLAS.
        J_free = J_arm.copy()
        idx = np.flatnonzero(held)
        J_held = np.empty((idx.size, 6)).T
        for c in range(idx.size):
            J_free[:, idx[c]] = 0.0
            J_held[:, c] = J_arm[:, idx[c]]
        U, s, Vt = _svd(J_free)
        gain, _ = dls_gains(s, damping, threshold)
        qdot = Vt.T @ (gain * (U.T @ (rhs - J_held @ held_rate[idx])))
        for c in range(idx.size):
            qdot[idx[c]] = held_rate[idx[c]]

    # Push away from limits in the null space of both tasks (zero unless redundancy remains).
    z = np.zeros(6)
    for i in range(6):
        inside_down = margin - dist_down[i]
        inside_up = margin - dist_up[i]
        inside_down = 0.0 if inside_down < 0.0 else inside_down
        inside_up = 0.0 if inside_up < 0.0 else inside_up
        if not held[i]:
            z[i] = avoidance_gain * (inside_down - inside_up)
    if np.any(z != 0.0):
        push = z - Vt.T @ (gain * s * (Vt @ z))
        # Shorten the push (never reverse it) so that every joint stays within its cap.
        alpha, moving = 1.0, False
        for i in range(6):
            if held[i]:
                push[i] = 0.0
            elif abs(push[i]) > 1e-12:
                room = cap_up[i] - qdot[i] if push[i] > 0.0 else cap_down[i] - qdot[i]
                if not moving or room / push[i] < alpha:
                    alpha, moving = room / push[i], True
        if moving:
            qdot = qdot + _clip(alpha, 0.0, 1.0) * push
    return qdot, sigma_min, held


@numba.njit(cache=True, nogil=True, error_model="numpy")
def arm_command(
    J: FloatArray,
    rhs: FloatArray,
    q_arm: FloatArray,
    joint_speed: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    damping: float,
    threshold: float,
    margin: float,
    avoidance_gain: float,
    base_ratio: float,
    dt_s: float,
) -> tuple[FloatArray, FloatArray, NDArray[np.int64], float, float]:  # pragma: no cover (compiled)
    """The arm part of :meth:`loadshare.ik.TaskPriorityIK.solve`: rates, speed scale and joint targets.

    Args:
        J: (6, 9) whole-body Jacobian in ``base_link`` axes; columns 3–8 are the arm's.
        rhs: (6,) arm task velocity (relative twist plus pose correction, pre-scaled).
        q_arm, joint_speed, lower, upper, damping, threshold, margin, avoidance_gain: as in
            :func:`solve_arm`.
        base_ratio: largest ratio of a base speed (planar, yaw) to its limit.
        dt_s: control period [s].

    Returns:
        (scaled arm rates (6,) [rad/s], joint targets (6,) [rad], indices of held joints,
        σ_min, the speed scale ≤ 1 of the whole solution).
    """
    J_arm = np.ascontiguousarray(J[:, 3:])
    rhs = np.ascontiguousarray(rhs)
    qdot, sigma_min, held = solve_arm(
        J_arm, rhs, q_arm, joint_speed, lower, upper, damping, threshold, margin, avoidance_gain
    )
    ratio = abs(qdot[0]) / joint_speed[0]
    for i in range(1, 6):
        r = abs(qdot[i]) / joint_speed[i]
        if r > ratio or math.isnan(r):  # np.max: NaN wins
            ratio = r
    if base_ratio > ratio:
        ratio = base_ratio
    scale = 1.0 if ratio <= 1.0 else 1.0 / ratio
    if scale < 1.0:
        qdot = qdot * scale
    target = np.empty(6)
    for i in range(6):
        target[i] = _clip(q_arm[i] + dt_s * qdot[i], lower[i], upper[i])
    return qdot, target, np.flatnonzero(held), sigma_min, scale
