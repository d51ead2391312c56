"""Compiled (numba) loops of :mod:`loadshare.safety.filter`: the same arithmetic, without numpy calls.

Each kernel performs, element by element and in the same order, the operations of the numpy code it
replaced (kept in ``tests/reference/safety_filter.py``), so the results are equal to the bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare._blas_kernels import dot2_row, points_in_frame, row_dot3
from loadshare._exact_math_kernels import hypot
from loadshare.footprint import rectangle_sd_local
from loadshare.io_types import FloatArray
from loadshare.safety._backup_kernels import brake_step, clearance_bound, maneuver_poses
from loadshare.safety._bounds_kernels import (
    bound_rows,
    budget_setup,
    candidate_bounds,
    choose_bounds,
)
from loadshare.safety._qp_kernels import daqp_inputs

_CELL_SCALE = np.array([1.0, 2.0, 4.0, 8.0])  # 2**level of the decimation cells


@numba.njit(cache=True, nogil=True, error_model="numpy")
def body_points(pts: FloatArray, local: FloatArray, hx: float, hy: float, real_above: float,
                restrict_m: float, decimate_above: int, cell_m: float
                ) -> tuple[float, FloatArray, FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """(clearance, points, local points, distances) of one body, restricted and decimated.

    Rows of ``pts`` with a non-finite coordinate are skipped. The clearance is the smallest signed
    distance of the points deeper than ``real_above`` (the others are artefacts); of those, the
    points closer than ``restrict_m`` are kept, one per grid cell when there are more than
    ``decimate_above`` (cells of ``cell_m`` within 0.2 m, doubling with every doubling of the
    clearance beyond, at most 8×; the point kept is the first of its cell, the cells in the order of
    their key, as ``np.unique`` gives them).
    """
    n = pts.shape[0]
    d = np.empty(n)
    near = np.empty(n, dtype=np.intp)
    clearance = math.inf
    k = 0
    for i in range(n):
        if not (math.isfinite(pts[i, 0]) and math.isfinite(pts[i, 1])):
            continue  # a non-finite point is not there (as if removed beforehand)
        di = rectangle_sd_local(local[i, 0], local[i, 1], hx, hy)[0]
        if di > real_above:
            clearance = min(clearance, di)
            if di < restrict_m:
                d[k] = di
                near[k] = i
                k += 1
    if k <= decimate_above:
        order = near[:k]
        dist = d[:k].copy()
    else:
        # One point per cell: the first of its cell in scan order, the cells in the order of their
        # key (what a stable argsort and np.unique gave). The first points of the cells are found
        # with an open-addressing table, and only the distinct keys are sorted.
        size = 1
        while size < 2 * k:
            size *= 2
        mask = size - 1
        slot_key = np.empty(size, dtype=np.int64)
        slot_of = np.full(size, -1, dtype=np.intp)  # index into the distinct cells, -1: empty
        cell_key = np.empty(k, dtype=np.int64)
        cell_first = np.empty(k, dtype=np.intp)
        m = 0
        for q in range(k):
            # level = clip(floor(log2(x)) + 1, 0, 3) for x = max(d, 1e-9) / 0.2, by comparisons
            # (equal to the logarithm's at every double: log2 is exact at powers of two)
            x = max(d[q], 1e-9) / 0.2
            level = 0 if x < 1.0 else (1 if x < 2.0 else (2 if x < 4.0 else 3))
            cell = cell_m * _CELL_SCALE[level]
            i = near[q]
            cx = np.int64(math.floor(pts[i, 0] / cell))
            cy = np.int64(math.floor(pts[i, 1] / cell))
            key = ((cx & 0x3FFFFFFF) << 32) ^ ((cy & 0x3FFFFFFF) << 2) ^ np.int64(level)
            h = ((key ^ (key >> 29)) * np.int64(-7046029254386353131)) >> 20
            j = h & mask
            while True:
                c = slot_of[j]
                if c < 0:
                    slot_of[j] = m
                    slot_key[j] = key
                    cell_key[m] = key
                    cell_first[m] = q
                    m += 1
                    break
                if slot_key[j] == key:
                    break
                j = (j + 1) & mask
        perm = np.argsort(cell_key[:m])
        order = np.empty(m, dtype=np.intp)
        dist = np.empty(m)
        for q in range(m):
            first = cell_first[perm[q]]
            order[q] = near[first]
            dist[q] = d[first]
    out_p = np.empty((order.size, 2))
    out_l = np.empty((order.size, 2))
    for q in range(order.size):
        i = order[q]
        out_p[q, 0] = pts[i, 0]
        out_p[q, 1] = pts[i, 1]
        out_l[q, 0] = local[i, 0]
        out_l[q, 1] = local[i, 1]
    return clearance, out_p, out_l, dist


@numba.njit(cache=True, nogil=True, error_model="numpy")
def within(points: FloatArray, local: FloatArray, distance: FloatArray, limit_m: float
           ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """The points (base, body frame) closer than ``limit_m``."""
    n = distance.size
    k = 0
    for i in range(n):
        if distance[i] < limit_m:
            k += 1
    out_p = np.empty((k, 2))
    out_l = np.empty((k, 2))
    q = 0
    for i in range(n):
        if distance[i] < limit_m:
            out_p[q, 0] = points[i, 0]
            out_p[q, 1] = points[i, 1]
            out_l[q, 0] = local[i, 0]
            out_l[q, 1] = local[i, 1]
            q += 1
    return out_p, out_l




# Columns of the body table (one row per rectangle, the footprint first).
BODY_HX, BODY_HY, BODY_CX, BODY_CY, BODY_YAW, BODY_RADIUS, BODY_REAL_ABOVE, BODY_MOVED = range(8)
BODY_COLUMNS = 8
# Planes of the bound state (12, M, 4): the candidates, then what BudgetRows derives from them
# (ALLOWED: 1.0 where a bound may certify its point this step).
N_X, N_Y, G, RHO, BUDGET, SIGN_G, ABS_G, NEED_L, NEED_R, OWED_L, OWED_R, ALLOWED = range(12)
STATE_PLANES = 12
# Columns of a body's shape (one row per extra rectangle): half-extents, centre, yaw in base_link.
SHAPE_HX, SHAPE_HY, SHAPE_CX, SHAPE_CY, SHAPE_YAW = range(5)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bodies_table(footprint_hx: float, footprint_hy: float, shapes: FloatArray,
                 above_inside: NDArray[np.bool_], above_m: float, penetration_m: float
                 ) -> tuple[FloatArray, FloatArray, float]:  # pragma: no cover (compiled)
    """The body table (``BODY_*`` columns: the footprint, then the ``shapes`` in order), the moved
    bodies' frames (k, 7): (body, cx, cy, and the rotation row by row), and the largest radius.

    A body's radius is ``hypot(cx, cy) + hypot(hx, hy)`` (CPython's ``math.hypot``); it is moved
    when its centre or yaw is not zero; its ``BODY_REAL_ABOVE`` is ``above_m`` where
    ``above_inside`` (the board: see ``SafetyFilter.set_extra_bodies``), else ``penetration_m``.
    The largest radius is Python's ``max`` of the list (the first of equals; NaN as ``max`` has it).
    """
    k = shapes.shape[0] + 1
    table = np.empty((k, BODY_COLUMNS))
    n_moved = 0
    for i in range(k):
        if i == 0:
            hx, hy, cx, cy, yaw, above = footprint_hx, footprint_hy, 0.0, 0.0, 0.0, False
        else:
            hx, hy = shapes[i - 1, SHAPE_HX], shapes[i - 1, SHAPE_HY]
            cx, cy, yaw = shapes[i - 1, SHAPE_CX], shapes[i - 1, SHAPE_CY], shapes[i - 1, SHAPE_YAW]
            above = above_inside[i - 1]
        moved = cx != 0.0 or cy != 0.0 or yaw != 0.0
        table[i, BODY_HX] = hx
        table[i, BODY_HY] = hy
        table[i, BODY_CX] = cx
        table[i, BODY_CY] = cy
        table[i, BODY_YAW] = yaw
        table[i, BODY_RADIUS] = hypot(cx, cy) + hypot(hx, hy)
        table[i, BODY_REAL_ABOVE] = above_m if above else penetration_m
        table[i, BODY_MOVED] = 1.0 if moved else 0.0
        n_moved += 1 if moved else 0
    frames = np.empty((n_moved, 7))
    j = 0
    radius = table[0, BODY_RADIUS]
    for i in range(k):
        if i > 0 and table[i, BODY_RADIUS] > radius:
            radius = table[i, BODY_RADIUS]
        if table[i, BODY_MOVED] != 0.0:
            yaw = table[i, BODY_YAW]
            c, s = math.cos(yaw), math.sin(yaw)
            frames[j, 0] = i
            frames[j, 1] = table[i, BODY_CX]
            frames[j, 2] = table[i, BODY_CY]
            frames[j, 3] = c
            frames[j, 4] = -s
            frames[j, 5] = s
            frames[j, 6] = c
            j += 1
    return table, frames, radius


@numba.njit(cache=True, nogil=True, error_model="numpy")
def yaw_terms(omega: float, yaw_decel: float, delay_s: float
              ) -> tuple[float, float]:  # pragma: no cover (compiled)
    """(sign of ω, 1 for 0; the yaw stopping angle Θ = |ω|τ + ω²/(2α)) (``BudgetRows._yaw_terms``)."""
    s = max(abs(omega), 0.0)
    theta = s * delay_s + s * s / (2.0 * yaw_decel)
    return (math.copysign(1.0, omega) if omega != 0.0 else 1.0), theta


@numba.njit(cache=True, nogil=True, error_model="numpy")
def gather_rows(pts: FloatArray, local_all: FloatArray, bodies: FloatArray, restrict_m: float,
                influence_m: float, d_stop_m: float, decimate_above: int, cell_m: float,
                u_ref: FloatArray, has_prev: bool, prev: FloatArray, decel: float, yaw_decel: float,
                delay_s: float, dt_s: float, bonus: FloatArray, yaw_share: float, speed_limit: float,
                yaw_limit: float
                ) -> tuple[float, FloatArray, NDArray[np.intp], FloatArray, FloatArray,
                           FloatArray]:  # pragma: no cover (compiled)
    """One call's points and rows: what ``SafetyFilter.filter`` did with numpy glue, body by body.

    Per body (row of ``bodies``; its points in its frame are ``local_all[b]`` when it is moved or
    rotated, else ``pts``): :func:`body_points` restricted to ``restrict_m`` (the points the
    verification may look at), of those the ones closer than ``influence_m`` and their
    ``candidate_bounds``; the bounds of all bodies stacked; ``BudgetRows`` (``budget_setup``), the
    choice at ``u_ref`` (``choose_bounds``) and its rows (``bound_rows``).

    Returns:
        (clearance, seen points (K, 3) as x, y and the clearance to their body, indices
        (offsets of each body's seen points (nb + 1,), the chosen bound of every point (M,), the
        point of every linear row (L,), one after the other), bound state (12, M, 4) with the
        allowed bounds as 1.0 in plane ALLOWED, A, b); M = 0 when no point is within
        ``influence_m`` (then the state, A and b are empty). Few arrays: returning each costs
        about a microsecond.
    """
    nb = bodies.shape[0]
    clearance = math.inf
    seen_p = []
    seen_d = []
    near_p = []
    near_l = []
    offsets = np.zeros(nb + 1, dtype=np.intp)
    m = 0
    for bi in range(nb):
        local = local_all[bi] if bodies[bi, BODY_MOVED] != 0.0 else pts
        c, P, L, D = body_points(pts, local, bodies[bi, BODY_HX], bodies[bi, BODY_HY],
                                 bodies[bi, BODY_REAL_ABOVE], restrict_m, decimate_above, cell_m)
        clearance = min(clearance, c)
        seen_p.append(P)
        seen_d.append(D)
        offsets[bi + 1] = offsets[bi] + D.size
        Pn, Ln = within(P, L, D, influence_m)
        near_p.append(Pn)
        near_l.append(Ln)
        m += Pn.shape[0]
    seen = np.empty((offsets[nb], 3))
    for bi in range(nb):
        o = offsets[bi]
        for q in range(seen_d[bi].size):
            seen[o + q, 0] = seen_p[bi][q, 0]
            seen[o + q, 1] = seen_p[bi][q, 1]
            seen[o + q, 2] = seen_d[bi][q]
    state = np.empty((STATE_PLANES, m, 4))
    if m == 0:
        return clearance, seen, offsets, state, np.zeros((0, 3)), np.zeros(0)
    valid = np.zeros((m, 4), dtype=np.bool_)
    row = 0
    for bi in range(nb):
        n = near_p[bi].shape[0]
        if n == 0:
            continue
        n_x, n_y, g, rho, budget, ok = candidate_bounds(
            near_p[bi], near_l[bi], bodies[bi, BODY_HX], bodies[bi, BODY_HY], bodies[bi, BODY_YAW],
            bodies[bi, BODY_RADIUS], d_stop_m)
        for i in range(n):
            for j in range(4):
                state[N_X, row + i, j] = n_x[i, j]
                state[N_Y, row + i, j] = n_y[i, j]
                state[G, row + i, j] = g[i, j]
                state[RHO, row + i, j] = rho[i, j]
                state[BUDGET, row + i, j] = budget[i, j]
                valid[row + i, j] = ok[i, j]
        row += n
    ref_sign, ref_theta = yaw_terms(u_ref[2], yaw_decel, delay_s)
    p0 = p1 = prev_sign = prev_theta = 0.0
    if has_prev:
        p0 = prev[0]
        p1 = prev[1]
        w = prev[2]
        prev_sign, prev_theta = yaw_terms(math.copysign(max(abs(w) - yaw_decel * dt_s, 0.0), w),
                                          yaw_decel, delay_s)
    sign_g, abs_g, need_l, need_r, owed_l, owed_r, allowed = budget_setup(
        state[N_X], state[N_Y], state[G], state[RHO], state[BUDGET], valid, u_ref[0], u_ref[1],
        ref_sign, ref_theta, has_prev, p0, p1, prev_sign, prev_theta, decel, delay_s, dt_s)
    state[SIGN_G] = sign_g
    state[ABS_G] = abs_g
    state[NEED_L] = need_l
    state[NEED_R] = need_r
    state[OWED_L] = owed_l
    state[OWED_R] = owed_r
    k = choose_bounds(state[BUDGET], state[N_X], state[N_Y], state[SIGN_G], state[ABS_G],
                      state[RHO], allowed, bonus, u_ref[0], u_ref[1], ref_sign, ref_theta, decel,
                      delay_s)
    A, b, point_of_row = bound_rows(k, state[BUDGET], state[OWED_L], state[OWED_R], state[NEED_L],
                                    state[NEED_R], state[N_X], state[N_Y], state[ABS_G],
                                    state[RHO], state[SIGN_G], yaw_share, decel, yaw_decel,
                                    delay_s, speed_limit, yaw_limit)
    for i in range(m):
        for j in range(4):
            state[ALLOWED, i, j] = 1.0 if allowed[i, j] else 0.0
    index = np.empty(nb + 1 + m + point_of_row.size, dtype=np.intp)
    index[:nb + 1] = offsets
    index[nb + 1:nb + 1 + m] = k
    index[nb + 1 + m:] = point_of_row
    return clearance, seen, index, state, A, b



@numba.njit(cache=True, nogil=True, error_model="numpy")
def gather_rows_in_frames(pts: FloatArray, frames: FloatArray, bodies: FloatArray,
                          restrict_m: float, influence_m: float, d_stop_m: float,
                          decimate_above: int, cell_m: float, u_ref: FloatArray, has_prev: bool,
                          prev: FloatArray, decel: float, yaw_decel: float, delay_s: float,
                          dt_s: float, bonus: FloatArray, yaw_share: float, speed_limit: float,
                          yaw_limit: float
                          ) -> tuple[float, FloatArray, NDArray[np.intp], FloatArray, FloatArray,
                                     FloatArray]:  # pragma: no cover (compiled)
    """:func:`gather_rows` with the points put in each moved body's frame first, in one call.

    ``frames`` holds one row per body moved or turned on the base: (body, cx, cy, r00, r01,
    r10, r11), and that body's points are ``(pts − c) @ R`` as numpy rounds them
    (:func:`~loadshare._blas_kernels.points_in_frame`), as ``SafetyFilter._seen`` computed them
    body by body before."""
    local_all = np.empty((bodies.shape[0], pts.shape[0], 2))
    for f in range(frames.shape[0]):
        points_in_frame(pts, frames[f, 1], frames[f, 2], frames[f, 3], frames[f, 4], frames[f, 5],
                        frames[f, 6], local_all[int(frames[f, 0])])
    return gather_rows(pts, local_all, bodies, restrict_m, influence_m, d_stop_m, decimate_above,
                       cell_m, u_ref, has_prev, prev, decel, yaw_decel, delay_s, dt_s, bonus,
                       yaw_share, speed_limit, yaw_limit)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def rechoose(state: FloatArray, bonus: FloatArray, u: FloatArray, k_prev: NDArray[np.intp],
             decel: float, yaw_decel: float, delay_s: float, yaw_share: float, speed_limit: float,
             yaw_limit: float
             ) -> tuple[NDArray[np.intp], bool, FloatArray, FloatArray]:  # pragma: no cover
    """The bounds chosen at the twist ``u`` (``BudgetRows.choose``) and, when any changed from
    ``k_prev``, their rows (``rows``).

    Returns:
        (indices: the chosen bounds (M,), 1 where the choice changed (M,), the point of every
        linear row (L,), one after the other; whether any changed; A; b).
    """
    m = k_prev.size
    allowed = np.empty((m, 4), dtype=np.bool_)
    for i in range(m):
        for j in range(4):
            allowed[i, j] = state[ALLOWED, i, j] != 0.0
    toward, theta = yaw_terms(u[2], yaw_decel, delay_s)
    k = choose_bounds(state[BUDGET], state[N_X], state[N_Y], state[SIGN_G], state[ABS_G],
                      state[RHO], allowed, bonus, u[0], u[1], toward, theta, decel, delay_s)
    changed = False
    for i in range(m):
        changed = changed or k[i] != k_prev[i]
    if not changed:
        return k, False, np.zeros((0, 3)), np.zeros(0)
    A, b, point_of_row = bound_rows(k, state[BUDGET], state[OWED_L], state[OWED_R], state[NEED_L],
                                    state[NEED_R], state[N_X], state[N_Y], state[ABS_G],
                                    state[RHO], state[SIGN_G], yaw_share, decel, yaw_decel,
                                    delay_s, speed_limit, yaw_limit)
    index = np.empty(2 * m + point_of_row.size, dtype=np.intp)
    for i in range(m):
        index[i] = k[i]
        index[m + i] = 1 if k[i] != k_prev[i] else 0
    index[2 * m:] = point_of_row
    return index, True, A, b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def qp_inputs(A: FloatArray, b: FloatArray, A_prev: FloatArray, has_prev: bool, A_hard: FloatArray,
              b_hard: FloatArray, W: FloatArray, u_ref: FloatArray, yaw_brake: float,
              linear_brake: float
              ) -> tuple[FloatArray, FloatArray, bool, bool]:  # pragma: no cover (compiled)
    """daqp's inputs of the filter's weighted projection (``SafetyFilter._solve``).

    From ``prev`` (``A_prev = A @ prev``) a row that cannot be met within one step becomes braking
    toward it: ``b_eff = max(b, A prev − brake)``, ``brake`` = ``yaw_brake`` (α dt) for a yaw row,
    ``linear_brake`` (a dt) else. The problem in ``z = W u``: rows ``[A; A_hard] W⁻¹``, bounds
    ``[b_eff; b_hard]``, then ``daqp_inputs`` of ``(W u_ref, rows, bounds)``.

    Returns:
        (rows, [f (3,) | upper (m + h,) | bounds (m + h,)] one after the other, relaxed: whether
        some b_eff > b + 1e-12, infeasible).
    """
    m = A.shape[0]
    h = A_hard.shape[0]
    rows = np.empty((m + h, 3))
    bounds = np.empty(m + h)
    relaxed = False
    for i in range(m):
        v = b[i]
        if has_prev:
            x = A_prev[i] - (yaw_brake if A[i, 2] != 0.0 else linear_brake)
            if math.isnan(v) or math.isnan(x):
                v = math.nan
            elif x > v:
                v = x
            relaxed = relaxed or v > b[i] + 1e-12
        bounds[i] = v
        for j in range(3):
            rows[i, j] = A[i, j] * (1.0 / W[j])
    for i in range(h):
        bounds[m + i] = b_hard[i]
        for j in range(3):
            rows[m + i, j] = A_hard[i, j] * (1.0 / W[j])
    z = np.empty(3)
    for j in range(3):
        z[j] = W[j] * u_ref[j]
    f, upper, infeasible = daqp_inputs(z, rows, bounds)
    vec = np.empty(3 + 2 * (m + h))
    vec[:3] = f
    vec[3:3 + m + h] = upper
    vec[3 + m + h:] = bounds
    return rows, vec, relaxed, infeasible


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _safe(twist: FloatArray, near_p: FloatArray, near_off: NDArray[np.intp], bodies: FloatArray,
          threshold: float, dt_s: float, hold_s: float, decel: float, yaw_decel: float,
          max_steps: int, coarse_samples: int, max_samples: int) -> bool:  # pragma: no cover
    """Whether every body's maneuver bound (``backup_clearance``) is ≥ ``threshold``."""
    poses, sweep = maneuver_poses(twist[0], twist[1], twist[2], dt_s, hold_s, decel, yaw_decel,
                                  max_steps)
    for bi in range(bodies.shape[0]):
        lo = near_off[bi]
        hi = near_off[bi + 1]
        if hi == lo:
            continue
        c = clearance_bound(poses, sweep, near_p[lo:hi], bodies[bi, BODY_HX], bodies[bi, BODY_HY],
                            bodies[bi, BODY_CX], bodies[bi, BODY_CY], bodies[bi, BODY_YAW],
                            bodies[bi, BODY_RADIUS], True, threshold, coarse_samples, max_samples)
        if not c >= threshold:
            return False
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def verify_twist(u: FloatArray, fallback: FloatArray, seen: FloatArray, seen_off: NDArray[np.intp],
                 bodies: FloatArray, threshold: float, limit_m: float, dt_s: float, hold_s: float,
                 decel: float, yaw_decel: float, max_steps: int, coarse_samples: int,
                 max_samples: int, bisections: int
                 ) -> tuple[FloatArray, bool]:  # pragma: no cover (compiled)
    """``SafetyFilter._verify``: ``u`` if its maneuver keeps ``threshold`` from every seen point
    closer than ``limit_m``, else the largest verified fraction of the way from ``fallback``
    (``bisections`` halvings), else ``fallback`` (not verified)."""
    nb = bodies.shape[0]
    near_off = np.zeros(nb + 1, dtype=np.intp)
    for bi in range(nb):
        n = 0
        for q in range(seen_off[bi], seen_off[bi + 1]):
            if seen[q, 2] < limit_m:
                n += 1
        near_off[bi + 1] = near_off[bi] + n
    if near_off[nb] == 0:
        return u, True
    near_p = np.empty((near_off[nb], 2))
    r = 0
    for q in range(seen.shape[0]):
        if seen[q, 2] < limit_m:
            near_p[r, 0] = seen[q, 0]
            near_p[r, 1] = seen[q, 1]
            r += 1
    args = (near_p, near_off, bodies, threshold, dt_s, hold_s, decel, yaw_decel, max_steps,
            coarse_samples, max_samples)
    if _safe(u, *args):
        return u, True
    if not _safe(fallback, *args):
        return fallback, False
    lo, hi = 0.0, 1.0
    step = np.empty(3)
    for j in range(3):
        step[j] = u[j] - fallback[j]
    trial = np.empty(3)
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        for j in range(3):
            trial[j] = fallback[j] + mid * step[j]
        if _safe(trial, *args):
            lo = mid
        else:
            hi = mid
    out = np.empty(3)
    for j in range(3):
        out[j] = fallback[j] + lo * step[j]
    return out, True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def hard_rows(prev: FloatArray, has_prev: bool, poly_normals: FloatArray, poly_rows: FloatArray,
              accel_rows: FloatArray, b_speed: FloatArray, speed_bound: float, accel_bound: float,
              yaw_accel_bound: float) -> tuple[FloatArray, FloatArray]:  # pragma: no cover
    """``SafetyFilter._hard_rows``: the speed 16-gon (``poly_rows``, ``b_speed``) or, from
    ``prev``, ``accel_rows`` with :func:`hard_bounds` of ``poly_normals @ prev[:2]`` (numpy's
    rounding of that product, :mod:`loadshare._blas_kernels`)."""
    if not has_prev:
        return poly_rows, b_speed
    n = poly_normals.shape[0]
    normals_prev = np.empty(n)
    for i in range(n):
        normals_prev[i] = dot2_row(poly_normals[i, 0], prev[0], poly_normals[i, 1], prev[1], n == 1)
    return accel_rows, hard_bounds(normals_prev, prev[2], speed_bound, accel_bound,
                                   yaw_accel_bound)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def solve_inputs(A: FloatArray, b: FloatArray, prev: FloatArray, has_prev: bool,
                 poly_normals: FloatArray, poly_rows: FloatArray, accel_rows: FloatArray,
                 b_speed: FloatArray, speed_bound: float, accel_bound: float,
                 yaw_accel_bound: float, W: FloatArray, u_ref: FloatArray, yaw_brake: float,
                 linear_brake: float
                 ) -> tuple[FloatArray, FloatArray, bool, bool]:  # pragma: no cover (compiled)
    """:func:`qp_inputs` of ``SafetyFilter._solve`` with its :func:`hard_rows` and ``A @ prev``
    made here, in one call. The products round as numpy's (:mod:`loadshare._blas_kernels`), so the
    inputs are those of the numpy calls to the bit."""
    A_hard, b_hard = hard_rows(prev, has_prev, poly_normals, poly_rows, accel_rows, b_speed,
                               speed_bound, accel_bound, yaw_accel_bound)
    if not has_prev:
        return qp_inputs(A, b, b, False, A_hard, b_hard, W, u_ref, yaw_brake, linear_brake)
    m = A.shape[0]
    A_prev = np.empty(m)
    for i in range(m):
        A_prev[i] = row_dot3(A[i, 0], prev[0], A[i, 1], prev[1], A[i, 2], prev[2], m == 1)
    return qp_inputs(A, b, A_prev, True, A_hard, b_hard, W, u_ref, yaw_brake, linear_brake)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def stopping_distance(speed: float, decel: float, delay_s: float) -> float:  # pragma: no cover
    """:func:`~loadshare.safety.bounds.stopping_distance` of one speed (the delay, then braking at
    ``decel``), in plain floats."""
    v = max(speed, 0.0)
    return v * delay_s + v * v / (2.0 * decel)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def influence_distance(v: float, w: float, a: float, alpha: float, tau: float, radius: float,
                       d_stop: float) -> float:  # pragma: no cover (compiled)
    """``SafetyFilter.influence_distance_m`` of the capped speeds: ``d_stop`` plus the stopping
    distance at ``v`` (deceleration ``a``) plus the farthest corner's at ``w`` (``radius θ +
    radius θ²/2``, θ the yaw stopping angle at ``alpha``), plus 1 cm."""
    theta = stopping_distance(w, alpha, tau)
    reach = stopping_distance(v, a, tau) + radius * theta + 0.5 * radius * theta * theta
    return d_stop + reach + 0.01


@numba.njit(cache=True, nogil=True, error_model="numpy")
def verify_command(u: FloatArray, prev: FloatArray, has_prev: bool, seen: FloatArray,
                   seen_off: NDArray[np.intp], bodies: FloatArray, verify_fraction: float,
                   d_stop: float, clearance: float, radius: float, dt_s: float, hold_s: float,
                   decel: float, yaw_decel: float, max_steps: int, coarse_samples: int,
                   max_samples: int, bisections: int
                   ) -> tuple[FloatArray, bool]:  # pragma: no cover (compiled)
    """``SafetyFilter._verify`` in one call: its threshold and reach, the fallback
    (``backup.brake_once`` of ``prev``, or rest) and :func:`verify_twist`, the plain floats of the
    Python code in the same order (CPython's ``math.hypot``: :mod:`loadshare._exact_math_kernels`)."""
    threshold = min(verify_fraction * d_stop, clearance - 1e-4)
    reach = (stopping_distance(hypot(u[0], u[1]), decel, hold_s)
             + radius * stopping_distance(abs(u[2]), yaw_decel, hold_s))
    fallback = np.zeros(3)
    if has_prev:
        fallback[0], fallback[1], fallback[2] = brake_step(prev[0], prev[1], prev[2], dt_s, decel,
                                                           yaw_decel)
    return verify_twist(u, fallback, seen, seen_off, bodies, threshold, threshold + reach + 0.05,
                        dt_s, hold_s, decel, yaw_decel, max_steps, coarse_samples, max_samples,
                        bisections)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def positive_indices(lam: FloatArray, m: int) -> NDArray[np.intp]:  # pragma: no cover (compiled)
    """``np.flatnonzero(lam[:m] > 0.0)``: the obstacle rows in the QP's active set."""
    n = 0
    for i in range(m):
        if lam[i] > 0.0:
            n += 1
    out = np.empty(n, dtype=np.intp)
    q = 0
    for i in range(m):
        if lam[i] > 0.0:
            out[q] = i
            q += 1
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def hard_bounds(normals_prev: FloatArray, yaw_prev: float, speed_bound: float, accel_bound: float,
                yaw_accel_bound: float) -> FloatArray:  # pragma: no cover (compiled)
    """Bounds of ``SafetyFilter._hard_rows`` from the previous command: the 16-gon of the speed
    limit, that of the acceleration limit about ``prev`` (``normals_prev`` = normals · prev), and
    the yaw rate within one step of acceleration of ``yaw_prev``."""
    n = normals_prev.size
    b = np.empty(2 * n + 2)
    for i in range(n):
        b[i] = speed_bound
        b[n + i] = normals_prev[i] + accel_bound
    b[2 * n] = yaw_prev + yaw_accel_bound
    b[2 * n + 1] = -yaw_prev + yaw_accel_bound
    return b
