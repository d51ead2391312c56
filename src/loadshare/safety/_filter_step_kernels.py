"""The safety filter's call from a previous command, in two compiled calls around the QP (issue 16).

``SafetyFilter.filter_checked`` with a finite request and a previous command (every controller
cycle: the limiter's first previous twist is zero) used to run a dozen compiled kernels with Python
between them. :func:`filter_prepare` does everything before daqp (the limited request, the
influence distance, the rows and daqp's inputs), :func:`filter_finish` everything after it (the
QP's solution, the first re-choice of the bounds, the guard, the verification and the result's
scale and state). Both call the kernels the Python called, in the same order and with the same
floats, so the result is the one of ``SafetyFilter._filter_in_python`` (the Python this replaced,
still the path without a previous command) to the bit. A case these calls do not finish (a second
re-choice, the least-violation QP, daqp failing) returns to that Python.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare._blas_kernels import max_row_excess, row_dot3
from loadshare._exact_math_kernels import hypot
from loadshare.io_types import FloatArray
from loadshare.safety._filter_kernels import (
    gather_rows_in_frames,
    influence_distance,
    rechoose,
    solve_inputs,
    verify_command,
)
from loadshare.safety._limits_kernels import limited_base
from loadshare.safety._qp_kernels import projection_by_daqp

# the constants of one filter, one float64 array (what SafetyFilter.__init__ sets once)
C_SPEED = 0  # limits.base_speed_mps
C_YAW_RATE = 1  # limits.base_yaw_rate_radps
C_ACCEL = 2  # limits.base_accel_mps2
C_YAW_ACCEL = 3  # limits.base_yaw_accel_radps2
C_DELAY = 4  # safety.delay_s
C_D_STOP = 5  # safety.d_stop_m
C_A = 6  # the rows' deceleration a
C_ALPHA = 7  # the yaw deceleration α
C_DECEL = 8  # the verification's deceleration min(decel, base_accel)
C_YAW_SHARE = 9  # safety.yaw_budget_fraction
C_COS_POLY = 10  # cos(π/16)
C_STOP_SPEED = 11  # safety.stop_speed_mps
C_DECIMATION_CELL = 12  # [m]
C_VERIFY_FRACTION = 13
N_CONSTS = 14
# the integers
I_DECIMATE_ABOVE = 0
I_MAX_STEPS = 1
I_COARSE_SAMPLES = 2
I_MAX_SAMPLES = 3
I_BISECTIONS = 4
N_INTS = 5

# stages of filter_prepare
STAGE_NO_ROW_VIOLATED = 0  # the request meets every row (or there is none): no QP
STAGE_QP = 1  # the QP's inputs are ready
STAGE_PYTHON = 2  # daqp's inputs have 0·z ≤ b < 0: the least-violation QP, in Python


@numba.njit(cache=True, nogil=True, error_model="numpy")
def filter_prepare(u_in: FloatArray, prev: FloatArray, pts: FloatArray, frames: FloatArray,
                   bodies: FloatArray, radius: float, dt: float, consts: FloatArray,
                   ints: NDArray[np.int64], bonus: FloatArray, poly_normals: FloatArray,
                   poly_rows: FloatArray, hard_rows_c: FloatArray, b_speed: FloatArray,
                   W: FloatArray
                   ) -> tuple[FloatArray, float, FloatArray, NDArray[np.intp], FloatArray,
                              FloatArray, FloatArray, int, FloatArray, FloatArray,
                              bool]:  # pragma: no cover (compiled)
    """Everything ``filter_checked`` did before the QP, from a finite ``u_in`` and ``prev``.

    Returns:
        (u_ref, clearance, seen points, indices, bound state, A, b (as ``gather_rows``), stage,
        daqp's rows and vector (``solve_inputs``; empty unless ``STAGE_QP``), relaxed).
    """
    speed = consts[C_SPEED]
    yaw_rate = consts[C_YAW_RATE]
    accel = consts[C_ACCEL]
    yaw_accel = consts[C_YAW_ACCEL]
    tau = max(consts[C_DELAY], dt)
    a = consts[C_A]
    alpha = consts[C_ALPHA]
    u_ref = limited_base(u_in, prev, dt, speed, yaw_rate, accel, yaw_accel)
    # influence_distance_m(dt, |prev_xy| + accel dt, |prev_z| + yaw_accel dt): the capped speeds
    v = hypot(prev[0], prev[1]) + accel * dt
    w = abs(prev[2]) + yaw_accel * dt
    v = speed if speed < v else v
    w = yaw_rate if yaw_rate < w else w
    influence = influence_distance(v, w, a, alpha, tau, radius, consts[C_D_STOP])
    clearance, seen, index, state, A, b = gather_rows_in_frames(
        pts, frames, bodies, influence + 0.05, influence, consts[C_D_STOP],
        ints[I_DECIMATE_ABOVE], consts[C_DECIMATION_CELL], u_ref, True, prev, a, alpha, tau, dt,
        bonus, consts[C_YAW_SHARE], speed, yaw_rate)
    qp_rows = np.zeros((0, 3))
    vec = np.zeros(0)
    relaxed = False
    stage = STAGE_NO_ROW_VIOLATED
    if state.shape[1] > 0 and max_row_excess(A, b, u_ref) > 1e-9:
        cos_poly = consts[C_COS_POLY]
        qp_rows, vec, relaxed, infeasible = solve_inputs(
            A, b, prev, True, poly_normals, poly_rows, hard_rows_c, b_speed, speed * cos_poly,
            accel * dt * cos_poly, yaw_accel * dt, W, u_ref, alpha * dt, a * dt)
        stage = STAGE_PYTHON if infeasible else STAGE_QP
    return u_ref, clearance, seen, index, state, A, b, stage, qp_rows, vec, relaxed


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _all_rows_within(A: FloatArray, b: FloatArray, u: FloatArray,
                     tol: float) -> bool:  # pragma: no cover (compiled)
    """``bool(np.all(A @ u <= b + tol))`` with numpy's rounding of the product (NaN: False)."""
    m = A.shape[0]
    single = m == 1
    for i in range(m):  # noqa: SIM110 (a loop: numba compiles it without a generator)
        if not row_dot3(A[i, 0], u[0], A[i, 1], u[1], A[i, 2], u[2], single) <= b[i] + tol:
            return False
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _norm3(x: float, y: float, z: float) -> float:  # pragma: no cover (compiled)
    """``filter._norm3``: summed in order as ``np.linalg.norm`` of a 3-vector."""
    return math.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def filter_finish(solved: bool, z: FloatArray, lam: FloatArray, relaxed: bool, u_ref: FloatArray,
                  A: FloatArray, b: FloatArray, state: FloatArray, index: NDArray[np.intp],
                  prev: FloatArray, seen: FloatArray, bodies: FloatArray, radius: float,
                  clearance: float, dt: float, consts: FloatArray, ints: NDArray[np.int64],
                  bonus: FloatArray, W: FloatArray
                  ) -> tuple[bool, FloatArray, bool, int, bool, float, float,
                             int]:  # pragma: no cover (compiled)
    """Everything ``filter_checked`` did after the QP: from daqp's ``z`` and ``lam`` when
    ``solved`` (else ``u_ref`` met every row), ``_apply_rows``' first re-choice and guard,
    ``_verify`` and the result's norms.

    Returns:
        (done: False when the re-choice needs another QP or the guard its checks (then nothing
        else is meaningful: the Python finishes), twist (3,), feasible, active obstacle rows,
        verified, scale, reduction, state: 0 ok, 1 slowing, 2 stopped).
    """
    speed = consts[C_SPEED]
    yaw_rate = consts[C_YAW_RATE]
    tau = max(consts[C_DELAY], dt)
    feasible = True
    n_active = 0
    u = u_ref
    if solved:
        u = np.empty(3)
        for j in range(3):
            u[j] = z[j] * (1.0 / W[j])
        feasible = not relaxed or _all_rows_within(A, b, u, 1e-6)
        n_lin = A.shape[0] - 2
        m = state.shape[1]
        nb1 = bodies.shape[0] + 1
        k = index[nb1:nb1 + m]
        point_of_row = index[nb1 + m:]
        for i in range(A.shape[0]):
            if lam[i] > 0.0:
                n_active += 1
        rindex, any_changed, A2, b2 = rechoose(
            state, bonus, u, k, consts[C_A], consts[C_ALPHA], tau, consts[C_YAW_SHARE], speed,
            yaw_rate)
        if any_changed:
            # the solution stays optimal when no active row changed and it meets the new rows
            changed = rindex[m:2 * m]
            for i in range(A.shape[0]):
                if not lam[i] > 0.0:
                    continue
                if i < n_lin:
                    if changed[point_of_row[i]] != 0:
                        return False, u, feasible, n_active, False, 0.0, 0.0, 0
                elif b2[b2.size - 2 + (i - n_lin)] != b[b.size - 2 + (i - n_lin)]:
                    return False, u, feasible, n_active, False, 0.0, 0.0, 0
            if not _all_rows_within(A2, b2, u, 1e-9):
                return False, u, feasible, n_active, False, 0.0, 0.0, 0
        for j in range(3):
            if not math.isfinite(u[j]):
                return False, u, feasible, n_active, False, 0.0, 0.0, 0
        u = limited_base(u, prev, dt, speed, yaw_rate, consts[C_ACCEL], consts[C_YAW_ACCEL])
    u, verified = verify_command(
        u, prev, True, seen, index[:bodies.shape[0] + 1], bodies, consts[C_VERIFY_FRACTION], consts[C_D_STOP],
        clearance, radius, dt, tau, consts[C_DECEL], consts[C_ALPHA], ints[I_MAX_STEPS],
        ints[I_COARSE_SAMPLES], ints[I_MAX_SAMPLES], ints[I_BISECTIONS])
    w0, w1, w2 = W[0], W[1], W[2]
    x, y, zz = u[0], u[1], u[2]
    rx, ry, rz = u_ref[0], u_ref[1], u_ref[2]
    w_ref = _norm3(w0 * rx, w1 * ry, w2 * rz)
    reduction = _norm3(w0 * (x - rx), w1 * (y - ry), w2 * (zz - rz))
    scale = 1.0
    if not w_ref <= 1e-12:
        r = _norm3(w0 * x, w1 * y, w2 * zz) / w_ref
        scale = r if r < 1.0 else 1.0
    code = 0
    if reduction > 1e-9:
        stop = consts[C_STOP_SPEED]
        code = 2 if hypot(x, y) <= stop and abs(zz) * w2 <= stop else 1
    return True, u.copy(), feasible, n_active, verified, scale, reduction, code


@numba.njit(cache=True, nogil=True, error_model="numpy")
def filter_step(u_in: FloatArray, prev: FloatArray, pts: FloatArray, frames: FloatArray,
                bodies: FloatArray, radius: float, dt: float, consts: FloatArray,
                ints: NDArray[np.int64], bonus: FloatArray, poly_normals: FloatArray,
                poly_rows: FloatArray, hard_rows_c: FloatArray, b_speed: FloatArray, W: FloatArray,
                settings: NDArray[np.int64]
                ) -> tuple[bool, FloatArray, FloatArray, float, float, float, int, int, int,
                           bool]:  # pragma: no cover (compiled)
    """:func:`filter_prepare`, daqp (its C solver, :func:`~._qp_kernels.projection_by_daqp`;
    only where ``_daqp_binding.AVAILABLE``) and :func:`filter_finish` in one compiled call.

    Returns:
        (done: False for what the Python finishes (then nothing else is meaningful), the twist,
        u_ref, scale, reduction, clearance, state code, active obstacle rows, rows' points,
        feasible and verified).
    """
    (u_ref, clearance, seen, index, state, A, b, stage, qp_rows, vec,
     relaxed) = filter_prepare(u_in, prev, pts, frames, bodies, radius, dt, consts, ints, bonus,
                               poly_normals, poly_rows, hard_rows_c, b_speed, W)
    n_points = state.shape[1]
    if stage == STAGE_PYTHON:
        return False, u_ref, u_ref, 0.0, 0.0, clearance, 0, 0, n_points, False
    solved = False
    z = np.zeros(3)
    lam = np.zeros(0)
    if stage == STAGE_QP:
        n_all = qp_rows.shape[0]
        solved, z, lam, _ = projection_by_daqp(vec[:3], qp_rows, vec[3:3 + n_all], settings)
        if not solved:
            return False, u_ref, u_ref, 0.0, 0.0, clearance, 0, 0, n_points, False
    done, u, feasible, n_active, verified, scale, reduction, code = filter_finish(
        solved, z, lam, relaxed, u_ref, A, b, state, index, prev, seen, bodies, radius, clearance,
        dt, consts, ints, bonus, W)
    return (done, u, u_ref, scale, reduction, clearance, code, n_active, n_points,
            feasible and verified)
