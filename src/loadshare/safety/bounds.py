"""Clearance bounds of obstacle points and their braking budgets: the safety filter's linear rows.

For every point near a rectangle fixed to the base, four lower bounds of its clearance are
candidates (columns): 0 the Euclidean signed distance (:mod:`loadshare.footprint`'s formula),
1 and 2 the distances to the lines of the nearest x and y faces, 3 the distance to the circle about
the base origin that holds the rectangle. Any bound ≥ ``d_stop`` certifies the point; the filter
keeps one per point, the one that least restricts the motion. Face lines leave motion along a wall
free next to a corner (the Euclidean bound "rounds" the corner); the circle is unchanged by
rotation, so far points never restrict yaw.

A bound with outward normal ``n`` (base axes) at obstacle point ``p`` shrinks at
``n·v + g ω`` with ``g = p_x n_y − p_y n_x``; turning by θ changes it by ``g sin θ + ρ (1 − cos θ)``
with ``ρ = n·p``. Stopping (linear approach ``s = n·v`` braked at ``a``, yaw braked at ``α``, both
after the delay ``τ``) uses up ``f_l(s) + f_r(ω)`` of its budget ``e = d − d_stop``:

    f_l(s) = s⁺τ + s⁺²/(2a),    f_r(ω) = max(±|g| Θ + ρ Θ²/2, 0),    Θ = |ω|τ + ω²/(2α)

(+ when turning toward the point). Each step the budget is split ``B_l + B_r = e``: first what the
previous command, braked once, still uses (so it remains feasible: the condition is invariant),
the rest where the request needs it. ``f_l(n·v) ≤ B_l`` and ``f_r(ω) ≤ B_r`` are then the linear
rows ``n·v ≤ v_max(B_l)`` and an interval of ω, with ``v_max`` the inverse of the stopping distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.io_types import FloatArray

BoolArray = NDArray[np.bool_]

_FACE_BONUS = np.array([0.0, 1e-7, 1e-7, 0.0])  # [m] on a tie prefer a face line


def braking_speed(budget: ArrayLike, decel: float, delay_s: float) -> FloatArray:
    """Largest speed that can still stop within ``budget`` after a delay.

    Solves ``v τ + v² / (2 a) = max(budget, 0)`` for v ≥ 0: ``v = −aτ + sqrt((aτ)² + 2 a budget)``.

    Args:
        budget: distance [m] (or angle [rad]) available for the stop.
        decel: braking deceleration a (> 0) [m/s²] (or [rad/s²]).
        delay_s: delay τ before braking starts (≥ 0) [s].

    Returns:
        The speed, element-wise (0 for a non-positive budget).
    """
    s = np.maximum(np.asarray(budget, dtype=np.float64), 0.0)
    at = decel * delay_s
    return np.sqrt(at * at + 2.0 * decel * s) - at


def stopping_distance(speed: ArrayLike, decel: float, delay_s: float) -> FloatArray:
    """Distance covered before stopping, ``s⁺ τ + s⁺² / (2 a)``: the inverse of :func:`braking_speed`."""
    s = np.maximum(np.asarray(speed, dtype=np.float64), 0.0)
    return s * delay_s + s * s / (2.0 * decel)


def rectangle_geometry(local_xy: FloatArray, half_extents_m: tuple[float, float]
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed distance and outward normal of points given in the rectangle's own frame.

    The formula of :func:`loadshare.footprint.rectangle_signed_distance` (the tests check that they
    agree exactly), inlined because the filter's hot path cannot afford its generality.

    Args:
        local_xy: (N, 2) points in the rectangle's frame [m].
        half_extents_m: (hx, hy) [m].

    Returns:
        (distance (N,) [m], normal x (N,), normal y (N,)): the normal is the direction in which the
        distance grows fastest, in the rectangle's axes.
    """
    sx = np.copysign(1.0, local_xy[:, 0])
    sy = np.copysign(1.0, local_xy[:, 1])
    qx = np.abs(local_xy[:, 0]) - half_extents_m[0]
    qy = np.abs(local_xy[:, 1]) - half_extents_m[1]
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    norm = np.sqrt(ox * ox + oy * oy)
    outside = norm > 0.0
    x_face = qx >= qy
    safe = np.where(outside, norm, 1.0)
    nx = np.where(outside, ox / safe, x_face) * sx
    ny = np.where(outside, oy / safe, ~x_face) * sy
    return norm + np.minimum(np.maximum(qx, qy), 0.0), nx, ny


@dataclass
class Candidates:
    """The four clearance bounds (columns) of every point (rows) near one or more rectangles.

    Attributes:
        n_x, n_y: (M, 4) outward unit normal in ``base_link`` axes.
        g: (M, 4) rate of approach per unit yaw rate [m/rad].
        rho: (M, 4) curvature ``n·p`` of the approach under rotation (≥ 0) [m/rad²].
        budget: (M, 4) ``max(d − d_stop, 0)`` [m].
        valid: (M, 4) bool: the bound may certify the point.
    """

    n_x: FloatArray
    n_y: FloatArray
    g: FloatArray
    rho: FloatArray
    budget: FloatArray
    valid: BoolArray

    @staticmethod
    def of_points(points_base: FloatArray, local: FloatArray, half_extents_m: tuple[float, float],
                  yaw_rad: float, radius_m: float, d_stop_m: float) -> Candidates:
        """The bounds of points near one rectangle.

        Args:
            points_base: (M, 2) the points in ``base_link`` [m].
            local: (M, 2) the same points in the rectangle's frame [m].
            half_extents_m: the rectangle's half-extents [m].
            yaw_rad: the rectangle's yaw in ``base_link`` [rad].
            radius_m: radius about the base origin of a circle holding the rectangle [m].
            d_stop_m: stop clearance [m].
        """
        m = points_base.shape[0]
        dist = np.empty((m, 4))
        n_x = np.zeros((m, 4))
        n_y = np.zeros((m, 4))
        dist[:, 0], n_x[:, 0], n_y[:, 0] = rectangle_geometry(local, half_extents_m)
        np.subtract(np.abs(local), half_extents_m, out=dist[:, 1:3])
        n_x[:, 1] = np.copysign(1.0, local[:, 0])
        n_y[:, 2] = np.copysign(1.0, local[:, 1])
        if yaw_rad != 0.0:
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            n_x[:, :3], n_y[:, :3] = c * n_x[:, :3] - s * n_y[:, :3], s * n_x[:, :3] + c * n_y[:, :3]
        px, py = points_base[:, :1], points_base[:, 1:]
        r = np.sqrt(points_base[:, 0] ** 2 + points_base[:, 1] ** 2)
        dist[:, 3] = r - radius_m
        r_safe = np.where(r > 0.0, r, 1.0)
        n_x[:, 3] = np.where(r > 0.0, points_base[:, 0] / r_safe, 1.0)
        n_y[:, 3] = points_base[:, 1] / r_safe
        g = px * n_y - py * n_x
        g[:, 3] = 0.0
        rho = np.maximum(px * n_x + py * n_y, 0.0)
        rho[:, 3] = 0.0
        valid = dist >= d_stop_m - 1e-6
        none_valid = ~valid.any(axis=1)
        if none_valid.any():
            # Already within d_stop: keep any non-negative bound from shrinking (budget 0).
            dn = dist[none_valid]
            valid[none_valid] = dn >= np.minimum(0.0, dn.max(axis=1))[:, None]
        # The Euclidean bound of a point facing a face is that face's bound: not a choice.
        same = np.abs(dist[:, :1] - dist[:, 1:3]) <= 1e-12
        valid[:, 0] &= ~(same & valid[:, 1:3]).any(axis=1)
        return Candidates(n_x, n_y, g, rho, np.maximum(dist - d_stop_m, 0.0), valid)

    @staticmethod
    def stack(parts: list[Candidates]) -> Candidates:
        """The bounds of several rectangles' points as one set."""
        if len(parts) == 1:
            return parts[0]
        return Candidates(*(np.vstack([getattr(p, f) for p in parts])
                            for f in ("n_x", "n_y", "g", "rho", "budget", "valid")))


class BudgetRows:
    """The budget split of every bound for one step, and the choice of bound per point.

    Args:
        cand: the candidate bounds.
        u_ref: (3,) the (limited) request.
        prev: (3,) the previous command, or None (then nothing is owed to it).
        decel, yaw_decel: braking decelerations a [m/s²] and α [rad/s²].
        delay_s: delay τ before braking [s].
        dt_s: control period [s].
        yaw_share: share of spare budget given to rotation.
    """

    def __init__(self, cand: Candidates, u_ref: FloatArray, prev: FloatArray | None, decel: float,
                 yaw_decel: float, delay_s: float, dt_s: float, yaw_share: float) -> None:
        self.c = cand
        self.a, self.alpha, self.tau, self.beta = decel, yaw_decel, delay_s, yaw_share
        self.sign_g = np.where(cand.g >= 0.0, 1.0, -1.0)
        self.abs_g = np.abs(cand.g)
        self.need_l = self.linear_use(u_ref)
        self.need_r = self.yaw_use(float(u_ref[2]))
        if prev is None:
            self.owed_l = np.zeros_like(self.need_l)
            self.owed_r = np.zeros_like(self.need_r)
            self.allowed = cand.valid
        else:
            self.owed_l = stopping_distance(cand.n_x * prev[0] + cand.n_y * prev[1] - decel * dt_s,
                                            decel, delay_s)
            w = float(prev[2])
            self.owed_r = self.yaw_use(math.copysign(max(abs(w) - yaw_decel * dt_s, 0.0), w))
            # The bound chosen last step still fits the braked previous command (its budget shrank
            # by no more than one step travelled); where none fits, a point just appeared.
            fits = cand.valid & (self.owed_l + self.owed_r <= cand.budget + 1e-12)
            none = ~fits.any(axis=1)
            fits[none] = cand.valid[none]
            self.allowed = fits

    def linear_use(self, u: FloatArray) -> FloatArray:
        """(M, 4) linear stopping distance of every bound at the twist ``u`` [m]."""
        return stopping_distance(self.c.n_x * u[0] + self.c.n_y * u[1], self.a, self.tau)

    def yaw_use(self, omega: float) -> FloatArray:
        """(M, 4) yaw stopping distance of every bound at the yaw rate ``omega`` [m]."""
        theta = float(stopping_distance(abs(omega), self.alpha, self.tau))
        toward = self.sign_g * (math.copysign(1.0, omega) if omega != 0.0 else 1.0)
        return np.maximum(toward * self.abs_g * theta + 0.5 * self.c.rho * theta * theta, 0.0)

    def choose(self, u: FloatArray) -> NDArray[np.intp]:
        """(M,) per point the allowed bound with the most budget left at the twist ``u``."""
        left = self.c.budget - self.linear_use(u) - self.yaw_use(float(u[2])) + _FACE_BONUS
        chosen: NDArray[np.intp] = np.argmax(np.where(self.allowed, left, -np.inf), axis=1)
        return chosen

    def rows(self, k: NDArray[np.intp], speed_limit: float,
             yaw_limit: float) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
        """Rows ``A u ≤ b`` of bound ``k[i]`` of every point, and the point of each linear row.

        One linear row per point whose speed bound is below ``speed_limit`` (the others cannot bind)
        and, last, two yaw rows: the smallest bound on +ω and on −ω.
        """
        c = self.c
        flat = np.arange(k.size) * c.budget.shape[1] + k  # one bound per point, as flat indices
        e = c.budget.take(flat)
        owed_l, owed_r = self.owed_l.take(flat), self.owed_r.take(flat)
        extra_l = np.maximum(self.need_l.take(flat) - owed_l, 0.0)
        extra = extra_l + np.maximum(self.need_r.take(flat) - owed_r, 0.0)
        spare = e - owed_l - owed_r
        # Spare budget goes where the request needs it; what remains is split by yaw_share.
        fits = extra <= spare
        budget_l = owed_l + np.where(fits, extra_l + (spare - extra) * (1.0 - self.beta),
                                     spare * extra_l / np.maximum(extra, 1e-300))
        short = spare < 0.0  # unrecoverable by the model: share in proportion to what is owed
        if short.any():
            budget_l[short] = e[short] * owed_l[short] / (owed_l[short] + owed_r[short])
        budget_r = np.maximum(e - budget_l, 0.0)
        v = braking_speed(budget_l, self.a, self.tau)
        lin = np.flatnonzero(v < speed_limit)
        A = np.zeros((lin.size + 2, 3))
        A[:-2, 0] = c.n_x.take(flat[lin])
        A[:-2, 1] = c.n_y.take(flat[lin])
        A[-2, 2] = 1.0
        A[-1, 2] = -1.0
        b = np.empty(A.shape[0])
        b[:-2] = v[lin]
        b[-2:] = yaw_limit
        # Largest stop angles toward / away from the point, from ρΘ²/2 ± |g|Θ = budget_r:
        # toward 2B / (sqrt(g² + 2ρB) + |g|), away (sqrt(g² + 2ρB) + |g|) / ρ (∞ for ρ = 0).
        abs_g, rho = self.abs_g.take(flat), c.rho.take(flat)
        turns = np.flatnonzero((abs_g > 1e-12) | (rho > 1e-12))
        if turns.size:
            abs_g, rho, budget_r = abs_g[turns], rho[turns], budget_r[turns]
            root_plus = np.sqrt(abs_g * abs_g + 2.0 * rho * budget_r) + abs_g
            theta_toward = np.divide(2.0 * budget_r, root_plus, out=np.zeros_like(rho),
                                     where=root_plus > 0.0)
            w_toward = braking_speed(theta_toward, self.alpha, self.tau)
            theta_away = np.divide(root_plus, rho, out=np.full_like(rho, np.inf), where=rho > 1e-12)
            w_away = braking_speed(theta_away, self.alpha, self.tau)
            positive = self.sign_g.take(flat[turns]) > 0.0
            b[-2] = min(float(np.where(positive, w_toward, w_away).min()), yaw_limit)
            b[-1] = min(float(np.where(positive, w_away, w_toward).min()), yaw_limit)
        return A, b, lin
