"""Compiled (numba) loops of :mod:`loadshare.safety.bounds`: the same arithmetic, without numpy calls.

Each kernel performs, element by element and in the same order, the operations of the numpy code it
replaced (:meth:`loadshare.safety.bounds.Candidates.of_points`, :class:`~loadshare.safety.bounds.BudgetRows`
and its ``choose`` and ``rows``), so the results agree with it to rounding: with a few hundred points
per call the cost of the filter was the number of numpy calls, not the points.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.footprint import rectangle_sd_local
from loadshare.io_types import FloatArray


@numba.njit(cache=True, nogil=True, error_model="numpy")
def candidate_bounds(points_base: FloatArray, local: FloatArray, hx: float, hy: float, yaw_rad: float,
                radius_m: float, d_stop_m: float
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                           NDArray[np.bool_]]:  # pragma: no cover (compiled)
    """(n_x, n_y, g, rho, budget, valid) of ``Candidates.of_points``, point by point."""
    m = points_base.shape[0]
    dist = np.empty((m, 4))
    n_x = np.zeros((m, 4))
    n_y = np.zeros((m, 4))
    g = np.zeros((m, 4))
    rho = np.zeros((m, 4))
    budget = np.empty((m, 4))
    valid = np.zeros((m, 4), dtype=np.bool_)
    rotate = yaw_rad != 0.0
    cy = math.cos(yaw_rad)
    sy_ = math.sin(yaw_rad)
    for i in range(m):
        lx = local[i, 0]
        ly = local[i, 1]
        sx = math.copysign(1.0, lx)
        sy = math.copysign(1.0, ly)
        dist[i, 0], n_x[i, 0], n_y[i, 0] = rectangle_sd_local(lx, ly, hx, hy)
        dist[i, 1] = abs(lx) - hx
        dist[i, 2] = abs(ly) - hy
        n_x[i, 1] = sx
        n_y[i, 2] = sy
        if rotate:
            for k in range(3):
                a = n_x[i, k]
                b = n_y[i, k]
                n_x[i, k] = cy * a - sy_ * b
                n_y[i, k] = sy_ * a + cy * b
        px = points_base[i, 0]
        py = points_base[i, 1]
        r = math.sqrt(px * px + py * py)
        dist[i, 3] = r - radius_m
        r_safe = r if r > 0.0 else 1.0
        n_x[i, 3] = px / r_safe if r > 0.0 else 1.0
        n_y[i, 3] = py / r_safe
        for k in range(3):
            g[i, k] = px * n_y[i, k] - py * n_x[i, k]
            rho[i, k] = max(px * n_x[i, k] + py * n_y[i, k], 0.0)
        any_valid = False
        for k in range(4):
            valid[i, k] = dist[i, k] >= d_stop_m - 1e-6
            any_valid = any_valid or valid[i, k]
        if not any_valid:
            # Already within d_stop: keep any non-negative bound from shrinking (budget 0).
            dmax = max(max(dist[i, 0], dist[i, 1]), max(dist[i, 2], dist[i, 3]))
            floor = min(0.0, dmax)
            for k in range(4):
                valid[i, k] = dist[i, k] >= floor
        face = False
        for k in range(1, 3):
            if abs(dist[i, 0] - dist[i, k]) <= 1e-12 and valid[i, k]:
                face = True
        if face:
            valid[i, 0] = False
        for k in range(4):
            budget[i, k] = max(dist[i, k] - d_stop_m, 0.0)
    return n_x, n_y, g, rho, budget, valid


@numba.njit(cache=True, nogil=True, error_model="numpy")
def budget_setup(n_x: FloatArray, n_y: FloatArray, g: FloatArray, rho: FloatArray,
                  budget: FloatArray, valid: NDArray[np.bool_], u0: float, u1: float,
                  ref_sign: float, ref_theta: float, has_prev: bool, p0: float, p1: float,
                  prev_sign: float, prev_theta: float, decel: float, delay_s: float, dt_s: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                             NDArray[np.bool_]]:  # pragma: no cover (compiled)
    """(sign_g, abs_g, need_l, need_r, owed_l, owed_r, allowed) of ``BudgetRows``."""
    m, cols = g.shape
    sign_g = np.empty((m, cols))
    abs_g = np.empty((m, cols))
    need_l = np.empty((m, cols))
    need_r = np.empty((m, cols))
    owed_l = np.zeros((m, cols))
    owed_r = np.zeros((m, cols))
    allowed = valid.copy()
    two_a = 2.0 * decel
    step = decel * dt_s
    for i in range(m):
        any_fit = False
        for k in range(cols):
            sg = 1.0 if g[i, k] >= 0.0 else -1.0
            ag = abs(g[i, k])
            sign_g[i, k] = sg
            abs_g[i, k] = ag
            s = max(n_x[i, k] * u0 + n_y[i, k] * u1, 0.0)
            need_l[i, k] = s * delay_s + s * s / two_a
            need_r[i, k] = max(sg * ref_sign * ag * ref_theta
                               + 0.5 * rho[i, k] * ref_theta * ref_theta, 0.0)
            if has_prev:
                s = max(n_x[i, k] * p0 + n_y[i, k] * p1 - step, 0.0)
                owed_l[i, k] = s * delay_s + s * s / two_a
                owed_r[i, k] = max(sg * prev_sign * ag * prev_theta
                                   + 0.5 * rho[i, k] * prev_theta * prev_theta, 0.0)
                fit = valid[i, k] and owed_l[i, k] + owed_r[i, k] <= budget[i, k] + 1e-12
                allowed[i, k] = fit
                any_fit = any_fit or fit
        if has_prev and not any_fit:
            # Where no bound fits the braked previous command, a point just appeared.
            for k in range(cols):
                allowed[i, k] = valid[i, k]
    return sign_g, abs_g, need_l, need_r, owed_l, owed_r, allowed


@numba.njit(cache=True, nogil=True, error_model="numpy")
def choose_bounds(budget: FloatArray, n_x: FloatArray, n_y: FloatArray, sign_g: FloatArray,
            abs_g: FloatArray, rho: FloatArray, allowed: NDArray[np.bool_], bonus: FloatArray,
            u0: float, u1: float, toward_sign: float, theta: float, decel: float,
            delay_s: float) -> NDArray[np.intp]:  # pragma: no cover (compiled)
    """Per point the allowed bound with the most budget left (see ``BudgetRows.choose``)."""
    m, cols = budget.shape
    out = np.zeros(m, dtype=np.intp)
    two_a = 2.0 * decel
    for i in range(m):
        best = -np.inf
        k_best = 0
        first = True
        for k in range(cols):
            s = max(n_x[i, k] * u0 + n_y[i, k] * u1, 0.0)
            lin = s * delay_s + s * s / two_a
            yaw = max(sign_g[i, k] * toward_sign * abs_g[i, k] * theta + 0.5 * rho[i, k] * theta * theta,
                      0.0)
            left = budget[i, k] - lin - yaw + bonus[k] if allowed[i, k] else -np.inf
            if first or left > best or (math.isnan(left) and not math.isnan(best)):
                best = left
                k_best = k
                first = False
                if math.isnan(left):
                    break
        out[i] = k_best
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bound_rows(k: NDArray[np.intp], budget: FloatArray, owed_l: FloatArray, owed_r: FloatArray,
          need_l: FloatArray, need_r: FloatArray, n_x: FloatArray, n_y: FloatArray,
          abs_g: FloatArray, rho: FloatArray, sign_g: FloatArray, beta: float, decel: float,
          yaw_decel: float, delay_s: float, speed_limit: float, yaw_limit: float
          ) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:  # pragma: no cover (compiled)
    """Rows ``A u ≤ b`` of bound ``k[i]`` of every point (see ``BudgetRows.rows``)."""
    m = k.size
    v = np.empty(m)
    n_lin = 0
    at = decel * delay_s
    two_a = 2.0 * decel
    yat = yaw_decel * delay_s
    two_alpha = 2.0 * yaw_decel
    w_pos = np.inf
    w_neg = np.inf
    any_turn = False
    for i in range(m):
        j = k[i]
        e = budget[i, j]
        ol = owed_l[i, j]
        orr = owed_r[i, j]
        extra_l = max(need_l[i, j] - ol, 0.0)
        extra = extra_l + max(need_r[i, j] - orr, 0.0)
        spare = e - ol - orr
        if extra <= spare:
            budget_l = ol + (extra_l + (spare - extra) * (1.0 - beta))
        else:
            budget_l = ol + spare * extra_l / max(extra, 1e-300)
        if spare < 0.0:
            budget_l = e * ol / (ol + orr)
        budget_r = max(e - budget_l, 0.0)
        s = max(budget_l, 0.0)
        v[i] = math.sqrt(at * at + two_a * s) - at
        if v[i] < speed_limit:
            n_lin += 1
        g = abs_g[i, j]
        r = rho[i, j]
        if g > 1e-12 or r > 1e-12:
            any_turn = True
            root_plus = math.sqrt(g * g + 2.0 * r * budget_r) + g
            theta_toward = 2.0 * budget_r / root_plus if root_plus > 0.0 else 0.0
            st = max(theta_toward, 0.0)
            w_toward = math.sqrt(yat * yat + two_alpha * st) - yat
            theta_away = root_plus / r if r > 1e-12 else np.inf
            sa = max(theta_away, 0.0)
            w_away = math.sqrt(yat * yat + two_alpha * sa) - yat
            if sign_g[i, j] > 0.0:
                w_pos = min(w_pos, w_toward)
                w_neg = min(w_neg, w_away)
            else:
                w_pos = min(w_pos, w_away)
                w_neg = min(w_neg, w_toward)
    A = np.zeros((n_lin + 2, 3))
    b = np.empty(n_lin + 2)
    lin = np.empty(n_lin, dtype=np.intp)
    q = 0
    for i in range(m):
        if v[i] < speed_limit:
            j = k[i]
            A[q, 0] = n_x[i, j]
            A[q, 1] = n_y[i, j]
            b[q] = v[i]
            lin[q] = i
            q += 1
    A[n_lin, 2] = 1.0
    A[n_lin + 1, 2] = -1.0
    b[n_lin] = yaw_limit
    b[n_lin + 1] = yaw_limit
    if any_turn:
        b[n_lin] = min(w_pos, yaw_limit)
        b[n_lin + 1] = min(w_neg, yaw_limit)
    return A, b, lin
