"""Compiled (numba) loops of :mod:`loadshare.obstacles.field`: the same arithmetic, without numpy calls.

Each kernel performs, element by element and in the same order, the operations of the numpy code it
replaced (kept in ``tests/reference/field_query.py``), so the results are equal to the bit: with a
few dozen points per query the cost was the number of numpy calls, not the points. The sums over
the points are numpy's: its pairwise summation (:func:`loadshare._blas_kernels.pairwise_sum`) and
the BLAS functions numpy calls for its dot products (:mod:`loadshare._numpy_blas`, in
:func:`field_potential`; where that library is not bound, :mod:`loadshare.obstacles.field` sums in
numpy).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._blas_kernels import pairwise_sum, vector_by_matrix, vector_dot
from loadshare._exact_math_kernels import py_max, py_min
from loadshare.footprint import rectangle_sd_local
from loadshare.io_types import FloatArray


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _power(t: float, p: float) -> float:  # pragma: no cover (compiled)
    """``t ** p`` as numpy's ``array ** scalar`` computes it (its fast paths: libm's pow(t, 2) is
    not always t·t)."""
    if p == 2.0:
        return t * t
    if p == 1.0:
        return t
    if p == 0.5:
        return math.sqrt(t)
    return t**p


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pair_geometry(base_pts: FloatArray, base_extra: FloatArray, board_pts: FloatArray,
                  board_extra: FloatArray, with_board: bool, x: float, y: float, c: float, s: float,
                  hx: float, hy: float, bfx: float, bfy: float, cb: float, sb: float, half: float,
                  half_w: float, lever_x: float, lever_y: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:  # pragma: no cover
    """Clearances, faded clearances, pose gradients (K, 3) and the minima (base, board).

    Base pairs first, then the board's (``with_board``). Per pair: the point in the rectangle's frame
    (origin, yaw cos/sin, centre offset ``half`` along x for the board), the signed distance and its
    outward normal, and the gradient with respect to the base pose; for the board the yaw column
    also carries the lever ``(lever_x, lever_y) = (−s bx − c by, c bx − s by)`` of its origin.
    """
    n_base = base_pts.shape[0]
    n_board = board_pts.shape[0] if with_board else 0
    n = n_base + n_board
    d = np.empty(n)
    d_eff = np.empty(n)
    g = np.empty((n, 3))
    clear_base = math.inf
    clear_board = math.inf
    for i in range(n):
        if i < n_base:
            px, py, extra = base_pts[i, 0], base_pts[i, 1], base_extra[i]
            fx, fy, cr, sr, ox, ex, ey = x, y, c, s, 0.0, hx, hy
        else:
            j = i - n_base
            px, py, extra = board_pts[j, 0], board_pts[j, 1], board_extra[j]
            fx, fy, cr, sr, ox, ex, ey = bfx, bfy, cb, sb, half, half, half_w
        rx = px - fx
        ry = py - fy
        lx = cr * rx + sr * ry - ox  # Rᵀ (p − origin) − offset
        ly = -sr * rx + cr * ry
        di, gx, gy = rectangle_sd_local(lx, ly, ex, ey)
        d[i] = di
        d_eff[i] = di + extra
        g0 = -(cr * gx - sr * gy)
        g1 = -(sr * gx + cr * gy)
        g2 = gx * ly - gy * (lx + ox)
        if i >= n_base:
            # The board rides on the base: its origin p + R(yaw)·b turns with the base yaw.
            g2 += g0 * lever_x + g1 * lever_y
            clear_board = min(clear_board, di)
        else:
            clear_base = min(clear_base, di)
        g[i, 0] = g0
        g[i, 1] = g1
        g[i, 2] = g2
    return d, d_eff, g, clear_base, clear_board


@numba.njit(cache=True, nogil=True, error_model="numpy")
def blend_terms(d: FloatArray, d_eff: FloatArray, g: FloatArray, cut: float, ignore_inside: float,
                d0: float, f0: float, p: float, tau: float
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover
    """Per used pair the soft-min weight m, barrier U, U', ∂m/∂d and the gradient row (K, 3).

    A pair is used when its faded clearance is below ``cut`` and it is not deeper inside than
    ``ignore_inside``; no pair is returned when none is within ``d0``.
    """
    n = d.shape[0]
    k = 0
    d_min = math.inf
    for i in range(n):
        if d_eff[i] < cut and d[i] > -ignore_inside:
            k += 1
            d_min = min(d_min, d_eff[i])
    if k == 0 or d_min >= d0:
        k = 0
    m = np.empty(k)
    u = np.empty(k)
    du = np.empty(k)
    dm = np.empty(k)
    gu = np.empty((k, 3))
    if k == 0:
        return m, u, du, dm, gu
    scale = f0 * d0 / (p + 1.0)
    cut2 = cut * cut
    q = 0
    for i in range(n):
        if not (d_eff[i] < cut and d[i] > -ignore_inside):
            continue
        de = d_eff[i]
        t = min(max(1.0 - de / d0, 0.0), 1.0)
        tp = _power(t, p)
        u[q] = scale * tp * t - f0 * min(de, 0.0)  # barrier U(d), C¹ at d0
        du[q] = -f0 * tp
        ratio = de / cut
        r = 1.0 - ratio * ratio  # taper s = r², flat near contact, zero with zero slope at cut
        e = math.exp(-(de - d_min) / tau)  # the common factor cancels in the ratio
        m[q] = r * r * e
        dm[q] = e * r * (-4.0 * de / cut2 - r / tau)
        gu[q, 0] = g[i, 0]
        gu[q, 1] = g[i, 1]
        gu[q, 2] = g[i, 2]
        q += 1
    return m, u, du, dm, gu



@numba.njit(cache=True, nogil=True, error_model="numpy")
def field_potential(base_pts: FloatArray, base_extra: FloatArray, board_pts: FloatArray,
                    board_extra: FloatArray, with_board: bool, x: float, y: float, c: float,
                    s: float, hx: float, hy: float, bfx: float, bfy: float, cb: float, sb: float,
                    half: float, half_w: float, lever_x: float, lever_y: float, cut: float,
                    ignore_inside: float, d0: float, f0: float, p: float, tau: float
                    ) -> tuple[float, FloatArray, float, float, int]:  # pragma: no cover
    """:func:`field_terms` and the soft-min's sums in one call: (U_total, ∂U/∂q (3,), clearance of
    the base, of the board, pairs used), as ``ObstacleField._numpy_sums`` forms them from the
    terms, to the bit: ``Σm`` by numpy's pairwise sum, ``m @ U`` and ``coef @ g`` by the BLAS
    functions numpy calls (only where :data:`loadshare._numpy_blas.AVAILABLE`)."""
    m, u, du, dm, g, clear_base, clear_board = field_terms(
        base_pts, base_extra, board_pts, board_extra, with_board, x, y, c, s, hx, hy, bfx, bfy, cb,
        sb, half, half_w, lever_x, lever_y, cut, ignore_inside, d0, f0, p, tau)
    k = m.shape[0]
    if k == 0:
        return 0.0, np.zeros(3), clear_base, clear_board, 0
    total = pairwise_sum(m, k)
    u_total = vector_dot(m, u) / total
    coef = np.empty(k)
    for i in range(k):
        coef[i] = (m[i] * du[i] + dm[i] * (u[i] - u_total)) / total
    return u_total, vector_by_matrix(coef, g), clear_base, clear_board, k


@numba.njit(cache=True, nogil=True, error_model="numpy")
def select_points(pts: FloatArray, conf: FloatArray, fade: float, cx: float, cy: float,
                  r_base: float, has_board: bool, mx: float, my: float, r_board: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                             FloatArray]:  # pragma: no cover (compiled)
    """``ObstacleField.update``'s selection: (kept, base points, base fades, board points, board fades).

    Finite points with a finite confidence; a point is the base's within ``r_base`` of (cx, cy),
    the board's within ``r_board`` of (mx, my) (when ``has_board``); its fade is
    ``fade·(1 − clip(confidence, 0, 1))``.
    """
    n = pts.shape[0]
    near_base = np.zeros(n, dtype=np.bool_)
    near_board = np.zeros(n, dtype=np.bool_)
    extra = np.empty(n)
    n_any = n_base = n_board = 0
    rb2 = r_base * r_base
    rm2 = r_board * r_board
    for i in range(n):
        px = pts[i, 0]
        py = pts[i, 1]
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(conf[i])):
            continue
        extra[i] = fade * (1.0 - min(max(conf[i], 0.0), 1.0))
        dx = px - cx
        dy = py - cy
        near_base[i] = dx * dx + dy * dy <= rb2
        if has_board:
            dx = px - mx
            dy = py - my
            near_board[i] = dx * dx + dy * dy <= rm2
        n_base += 1 if near_base[i] else 0
        n_board += 1 if near_board[i] else 0
        n_any += 1 if (near_base[i] or near_board[i]) else 0
    kept = np.empty((n_any, 2))
    base = np.empty((n_base, 2))
    base_extra = np.empty(n_base)
    board = np.empty((n_board, 2))
    board_extra = np.empty(n_board)
    a = b = c = 0
    for i in range(n):
        if near_base[i] or near_board[i]:
            kept[a, 0] = pts[i, 0]
            kept[a, 1] = pts[i, 1]
            a += 1
        if near_base[i]:
            base[b, 0] = pts[i, 0]
            base[b, 1] = pts[i, 1]
            base_extra[b] = extra[i]
            b += 1
        if near_board[i]:
            board[c, 0] = pts[i, 0]
            board[c, 1] = pts[i, 1]
            board_extra[c] = extra[i]
            c += 1
    return kept, base, base_extra, board, board_extra


@numba.njit(cache=True, nogil=True, error_model="numpy")
def field_terms(base_pts: FloatArray, base_extra: FloatArray, board_pts: FloatArray,
                board_extra: FloatArray, with_board: bool, x: float, y: float, c: float, s: float,
                hx: float, hy: float, bfx: float, bfy: float, cb: float, sb: float, half: float,
                half_w: float, lever_x: float, lever_y: float, cut: float, ignore_inside: float,
                d0: float, f0: float, p: float, tau: float
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, float,
                           float]:  # pragma: no cover (compiled)
    """:func:`pair_geometry`, then :func:`blend_terms` of its pairs, in one call: (m, U, U', ∂m/∂d,
    gradient rows (K, 3), clearance of the base, of the board)."""
    d, d_eff, g, clear_base, clear_board = pair_geometry(
        base_pts, base_extra, board_pts, board_extra, with_board, x, y, c, s, hx, hy, bfx, bfy, cb,
        sb, half, half_w, lever_x, lever_y)
    m, u, du, dm, gu = blend_terms(d, d_eff, g, cut, ignore_inside, d0, f0, p, tau)
    return m, u, du, dm, gu, clear_base, clear_board


# ObstacleField's constants in one array (ObstacleField._consts), for field_step
F_HX, F_HY, F_HALF_LENGTH, F_HALF_WIDTH, F_CUT, F_IGNORE_INSIDE, F_D0, F_F0, F_P, F_TAU = range(10)
F_LOWPASS_HZ, F_RATE_FORCE, F_RATE_TORQUE, F_INCLUDE_BOARD = range(10, 14)
F_SIZE = 14


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def step_period(dt_s: float) -> float:  # pragma: no cover (compiled)
    """The field model's period of one control step: ``dt_s`` clamped to [0, 0.1] s, 0 when not
    finite (Python's ``min(max(dt_s, 0.0), 0.1)``, as the field and the proposal take it)."""
    return py_min(py_max(dt_s, 0.0), 0.1) if math.isfinite(dt_s) else 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def filter_output(filt: FloatArray, raw0: float, raw1: float, raw2: float, dt_s: float,
                  lowpass_hz: float, rate_force: float, rate_torque: float
                  ) -> None:  # pragma: no cover (compiled)
    """The field's output filter on the raw wrench, in place: ``filt[:3]`` the low-pass state,
    ``filt[3:]`` the output after the rate limit, per axis (a rate of 0 disables its limit); the
    period ``dt_s`` clamped to [0, 0.1] s (0 when not finite)."""
    dt = step_period(dt_s)
    alpha = 1.0 if lowpass_hz <= 0.0 else 1.0 - math.exp(-2.0 * math.pi * lowpass_hz * dt)
    for i in range(3):
        raw = raw0 if i == 0 else (raw1 if i == 1 else raw2)
        rate = rate_torque if i == 2 else rate_force
        filt[i] = filt[i] + alpha * (raw - filt[i])
        step = rate * dt if rate > 0.0 else math.inf
        filt[3 + i] = filt[3 + i] + py_min(py_max(filt[i] - filt[3 + i], -step), step)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def field_step(base_pts: FloatArray, base_extra: FloatArray, board_pts: FloatArray,
               board_extra: FloatArray, consts: FloatArray, filt: FloatArray, x: float, y: float,
               yaw: float, has_board: bool, bx: float, by: float, byaw: float, dt_s: float
               ) -> tuple[float, float]:  # pragma: no cover (compiled)
    """One control step of the field on checked inputs (the floats of ``query_checked``): the
    potential's gradient (:func:`field_potential`) at the pose (x, y, yaw) with the board at
    (bx, by, byaw) in ``base_link`` (``has_board``), −∇U in ``base_link`` axes, then
    :func:`filter_output`. The filtered wrench is ``filt[3:]``.

    Returns:
        the clearances of the base and of the board [m].
    """
    with_board = consts[F_INCLUDE_BOARD] != 0.0 and has_board and board_pts.shape[0] > 0
    c = math.cos(yaw)
    s = math.sin(yaw)
    bfx = bfy = cb = sb = lever_x = lever_y = 0.0
    if with_board:
        cb = math.cos(yaw + byaw)
        sb = math.sin(yaw + byaw)
        bfx = x + c * bx - s * by
        bfy = y + s * bx + c * by
        lever_x = -s * bx - c * by
        lever_y = c * bx - s * by
    _, grad, clear_base, clear_board, _ = field_potential(
        base_pts, base_extra, board_pts, board_extra, with_board, x, y, c, s, consts[F_HX],
        consts[F_HY], bfx, bfy, cb, sb, consts[F_HALF_LENGTH], consts[F_HALF_WIDTH], lever_x,
        lever_y, consts[F_CUT], consts[F_IGNORE_INSIDE], consts[F_D0], consts[F_F0], consts[F_P],
        consts[F_TAU])
    g0 = grad[0]
    g1 = grad[1]
    g2 = grad[2]
    filter_output(filt, -(c * g0 + s * g1), -(-s * g0 + c * g1), -g2, dt_s, consts[F_LOWPASS_HZ],
                  consts[F_RATE_FORCE], consts[F_RATE_TORQUE])
    return clear_base, clear_board
