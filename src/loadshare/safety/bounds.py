"""Clearance bounds of obstacle points and their braking budgets: the safety filter's linear rows.

For every point near a rectangle fixed to the base, four lower bounds of its clearance are
candidates (columns): 0 the Euclidean signed distance (:func:`loadshare.footprint.rectangle_sd_local`),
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
from loadshare.safety._bounds_kernels import (
    bound_rows,
    budget_setup,
    candidate_bounds,
    choose_bounds,
)

BoolArray = NDArray[np.bool_]

FACE_BONUS = np.array([0.0, 1e-7, 1e-7, 0.0])  # [m] on a tie prefer a face line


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
        # A compiled loop over the points: column 0 is the rectangle signed distance and normal
        # (footprint.rectangle_distance_local),
        # 1 and 2 the x and y face lines, 3 the circle (normal toward the point); g = p × n and
        # ρ = max(n·p, 0) (both 0 for the circle). A bound is valid when ≥ d_stop (within 1e-6);
        # a point already within d_stop keeps its non-negative bounds (budget 0), and the
        # Euclidean bound of a point facing a face is that face's bound, not a choice.
        hx, hy = half_extents_m
        return Candidates(*candidate_bounds(np.ascontiguousarray(points_base, dtype=np.float64),
                                       np.ascontiguousarray(local, dtype=np.float64), float(hx),
                                       float(hy), float(yaw_rad), float(radius_m), float(d_stop_m)))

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
        ref_sign, ref_theta = self._yaw_terms(float(u_ref[2]))
        has_prev = prev is not None
        p0 = p1 = prev_sign = prev_theta = 0.0
        if prev is not None:
            p0, p1 = float(prev[0]), float(prev[1])
            w = float(prev[2])
            prev_sign, prev_theta = self._yaw_terms(math.copysign(max(abs(w) - yaw_decel * dt_s, 0.0), w))
        # need: the request's use of every bound; owed: that of the previous command braked once.
        # The bound chosen last step still fits the braked previous command (its budget shrank by
        # no more than one step travelled); where none fits, a point just appeared. (A compiled
        # loop: linear_use and yaw_use, element by element.)
        (self.sign_g, self.abs_g, self.need_l, self.need_r, self.owed_l, self.owed_r,
         self.allowed) = budget_setup(cand.n_x, cand.n_y, cand.g, cand.rho, cand.budget, cand.valid,
                                       float(u_ref[0]), float(u_ref[1]), ref_sign, ref_theta,
                                       has_prev, p0, p1, prev_sign, prev_theta, float(decel),
                                       float(delay_s), float(dt_s))

    def _yaw_terms(self, omega: float) -> tuple[float, float]:
        """(sign of ω, 1 for 0; the yaw stopping angle Θ at ``omega``) of :meth:`yaw_use`."""
        theta = float(stopping_distance(abs(omega), self.alpha, self.tau))
        return (math.copysign(1.0, omega) if omega != 0.0 else 1.0), theta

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
        toward, theta = self._yaw_terms(float(u[2]))
        c = self.c
        chosen: NDArray[np.intp] = choose_bounds(c.budget, c.n_x, c.n_y, self.sign_g, self.abs_g, c.rho,
                                           self.allowed, FACE_BONUS, float(u[0]), float(u[1]),
                                           toward, theta, self.a, self.tau)
        return chosen

    def rows(self, k: NDArray[np.intp], speed_limit: float,
             yaw_limit: float) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
        """Rows ``A u ≤ b`` of bound ``k[i]`` of every point, and the point of each linear row.

        One linear row per point whose speed bound is below ``speed_limit`` (the others cannot bind)
        and, last, two yaw rows: the smallest bound on +ω and on −ω.
        """
        c = self.c
        # A compiled loop over the points (the arithmetic, in order):
        #   spare = e − owed_l − owed_r; spare budget goes where the request needs it, what
        #   remains is split by yaw_share; when spare < 0 (unrecoverable by the model) the budget
        #   is shared in proportion to what is owed; v = braking_speed(B_l).
        # Largest stop angles toward / away from the point, from ρΘ²/2 ± |g|Θ = B_r:
        # toward 2B / (sqrt(g² + 2ρB) + |g|), away (sqrt(g² + 2ρB) + |g|) / ρ (∞ for ρ = 0).
        return bound_rows(np.ascontiguousarray(k, dtype=np.intp), c.budget, self.owed_l, self.owed_r,
                     self.need_l, self.need_r, c.n_x, c.n_y, self.abs_g, c.rho, self.sign_g,
                     float(self.beta), float(self.a), float(self.alpha), float(self.tau),
                     float(speed_limit), float(yaw_limit))
