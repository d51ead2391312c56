"""Reference: :class:`loadshare.safety.filter.SafetyFilter` as it was before its compiled point
gathering and verification (issue 16), numpy glue throughout (with the verification of
``reference/safety_backup.py``). Kept to check the compiled filter against it on seeded random inputs.
"""


from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.errors import InputError
from loadshare.io_types import FloatArray, StatusCode
from loadshare.params import LimitsParams, SafetyParams
from loadshare.safety.bounds import BudgetRows, Candidates, stopping_distance
from loadshare.safety.limits import base_speed_scale, controlled_stop_twist, limit_base_twist
from loadshare.safety.qp import project_onto_polyhedron
from reference.safety_backup import backup_clearance, brake_once

SafetyState = Literal["ok", "slowing", "stopped"]

_POLYGON_SIDES = 16
_COS_POLY = math.cos(math.pi / _POLYGON_SIDES)
_ANGLES = 2.0 * math.pi * (np.arange(_POLYGON_SIDES) + 0.5) / _POLYGON_SIDES
_POLY_NORMALS = np.column_stack([np.cos(_ANGLES), np.sin(_ANGLES)])  # edge normals of the 16-gon
_POLY_ROWS = np.hstack([_POLY_NORMALS, np.zeros((_POLYGON_SIDES, 1))])
_HARD_ROWS = np.vstack([_POLY_ROWS, _POLY_ROWS, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
_RECHOOSE = 3  # re-choices of the bounds at the solution (one suffices almost always)
_BISECTIONS = 4  # halvings of the back-off toward the braked previous command
_SLACK_WEIGHT = 1e3  # [-] sqrt of the penalty on a violation (1 mm/s costs like 1 m/s of deviation)
_VERIFY_FRACTION = 0.75  # the maneuver must keep this fraction of d_stop
_DECIMATION_CELL_M = 0.01  # [m] grid of the point decimation
_DECIMATE_ABOVE = 64  # points: fewer are used as they are
_STATE_CODES: dict[str, StatusCode] = {
    "ok": StatusCode.OK,
    "slowing": StatusCode.SLOWING_FOR_OBSTACLE,
    "stopped": StatusCode.STOPPED_FOR_OBSTACLE,
}


def decimate(pts: FloatArray, distance: FloatArray) -> NDArray[np.intp] | None:
    """Indices of one point per grid cell, cells growing with the clearance; None: keep all.

    A dense scan puts a point every 2–5 mm near the robot, and rows from points a few millimetres
    apart are the same constraint. Cells are 1 cm within 0.2 m of the body and double with every
    doubling of the clearance beyond (at most 8 cm): a dropped point lies within the cell diagonal
    of a kept one, under 1.4 cm where it matters (near a stop, inside the margin between ``d_stop``
    and the verified clearance) and under about 10 % of its clearance farther out, where it only
    sets how early the braking starts. Along a wall parallel to a face the face-line bounds of the
    kept points are exactly those of the dropped ones.
    """
    if pts.shape[0] <= _DECIMATE_ABOVE:
        return None
    level = np.clip(np.floor(np.log2(np.maximum(distance, 1e-9) / 0.2)) + 1.0, 0.0, 3.0)
    cell = _DECIMATION_CELL_M * np.exp2(level)
    cells = np.floor(pts / cell[:, None]).astype(np.int64)
    key = ((cells[:, 0] & 0x3FFFFFFF) << 32) ^ ((cells[:, 1] & 0x3FFFFFFF) << 2) ^ level.astype(np.int64)
    first: NDArray[np.intp] = np.unique(key, return_index=True)[1]
    return first


@dataclass(frozen=True)
class BodyRectangle:
    """A rectangle rigidly attached to the base that must keep clear of obstacles.

    Attributes:
        half_extents_m: (hx, hy) half side lengths [m].
        center_xy_m: centre in ``base_link`` [m].
        yaw_rad: orientation in ``base_link`` [rad].
    """

    half_extents_m: tuple[float, float]
    center_xy_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    above_what_is_inside: bool = False  # points under it (or within d_stop/2) are below it (the board)


@dataclass(frozen=True)
class SafetyResult:
    """Output of :meth:`SafetyFilter.filter`.

    Attributes:
        twist_base: (3,) safe (vx, vy, wz) in ``base_link`` [m/s, m/s, rad/s].
        twist_requested: (3,) the request after the speed/acceleration limits (what was filtered).
        scale: ``‖W twist_base‖ / ‖W twist_requested‖`` in [0, 1] (1: untouched or nothing asked).
        reduction: ``‖W (twist_base − twist_requested)‖`` [m/s].
        min_clearance_m: smallest clearance of a body to any point not ignored [m] (inf: none).
        state: ``ok`` (untouched), ``slowing`` (changed), ``stopped`` (brought to rest).
        n_active_constraints: obstacle rows in the QP's active set at the solution.
        n_points: points within the influence distance.
        feasible: False when the rows could not all be met within the acceleration limits or no
            verified command was found (then the base brakes as hard as the model allows).
    """

    twist_base: FloatArray
    twist_requested: FloatArray
    scale: float
    reduction: float
    min_clearance_m: float
    state: SafetyState
    n_active_constraints: int
    n_points: int
    feasible: bool = True

    @property
    def status_code(self) -> StatusCode:
        """The controller status this result maps to (ok, slowing/stopped for obstacle)."""
        return _STATE_CODES[self.state]


@dataclass
class _BodyPoints:
    """The points of one call that are not artefacts, seen from one body."""

    body: BodyRectangle
    points: FloatArray  # (N, 2) base_link [m]
    local: FloatArray  # (N, 2) body frame [m]
    distance: FloatArray  # (N,) signed clearance [m]

    def restrict(self, distance_m: float) -> None:
        """Keep only the points closer than ``distance_m``, decimated (see :func:`decimate`)."""
        near = self.distance < distance_m
        self.points, self.local, self.distance = self.points[near], self.local[near], self.distance[near]
        keep = decimate(self.points, self.distance)
        if keep is not None:
            self.points, self.local, self.distance = self.points[keep], self.local[keep], self.distance[keep]

    def within(self, distance_m: float) -> tuple[FloatArray, FloatArray]:
        """The points (base, body frame) closer than ``distance_m``."""
        near = self.distance < distance_m
        return self.points[near], self.local[near]


class SafetyFilter:
    """Minimal change of the base twist so that the base can always brake before ``d_stop``.

    Args:
        params: the safety parameters.
        limits: the base limits (speed, acceleration); braking never assumes more than these.
        footprint_half_extents_m: half-extents of the base footprint [m] (0.96 × 0.80 m Ridgeback).
        extra_bodies: further rectangles fixed to the base (e.g. a carried object), optional.
    """

    def __init__(self, params: SafetyParams, limits: LimitsParams,
                 footprint_half_extents_m: tuple[float, float] = (0.48, 0.40),
                 extra_bodies: tuple[BodyRectangle, ...] = ()) -> None:
        hx, hy = (float(v) for v in footprint_half_extents_m)
        if not (hx > 0.0 and hy > 0.0 and math.isfinite(hx) and math.isfinite(hy)):
            raise InputError(f"footprint_half_extents_m = {footprint_half_extents_m!r}: "
                             "must be two finite numbers > 0")
        self.params = params
        self.limits = limits
        self._footprint = BodyRectangle((hx, hy))
        self.set_extra_bodies(extra_bodies)
        self._decel = min(params.decel_mps2, limits.base_accel_mps2)
        self._a = self._decel * _COS_POLY / math.sqrt(2.0)
        self._alpha = min(params.yaw_decel_radps2, limits.base_yaw_accel_radps2)
        self._W = np.array([1.0, 1.0, params.yaw_weight_m])

    def set_extra_bodies(self, extra_bodies: tuple[BodyRectangle, ...]) -> None:
        """Replace the rectangles kept clear besides the footprint (e.g. the board and the arm at
        this cycle's pose relative to the base)."""
        self.bodies = (self._footprint, *extra_bodies)
        self._radii = [math.hypot(*b.center_xy_m) + math.hypot(*b.half_extents_m) for b in self.bodies]
        self._radius = max(self._radii)

    def influence_distance_m(self, dt_s: float, speed_mps: float | None = None,
                             yaw_rate_radps: float | None = None) -> float:
        """Clearance beyond which no point can constrain a command [m].

        ``d_stop`` plus the stopping distance at ``speed_mps`` plus that of the farthest body corner
        at ``yaw_rate_radps`` (defaults and caps: the limits), with the rows' deceleration.

        Args:
            dt_s: control period [s].
            speed_mps: largest linear speed considered [m/s].
            yaw_rate_radps: largest yaw rate considered [rad/s].
        """
        lim = self.limits
        tau = max(self.params.delay_s, dt_s)
        v = lim.base_speed_mps if speed_mps is None else min(speed_mps, lim.base_speed_mps)
        w = (lim.base_yaw_rate_radps if yaw_rate_radps is None
             else min(yaw_rate_radps, lim.base_yaw_rate_radps))
        theta = float(stopping_distance(w, self._alpha, tau))
        reach = (float(stopping_distance(v, self._a, tau))
                 + self._radius * theta + 0.5 * self._radius * theta * theta)
        return self.params.d_stop_m + reach + 0.01

    # ----------------------------------------------------------------------------------------------
    def filter(self, twist_base: ArrayLike, points_base: ArrayLike, dt_s: float,
               twist_prev: ArrayLike | None = None) -> SafetyResult:
        """Filter one desired base twist against the obstacle points.

        Args:
            twist_base: (3,) desired (vx, vy, wz) in ``base_link`` [m/s, m/s, rad/s]; a non-finite
                request is treated as a request to stop.
            points_base: (N, 2) obstacle points in ``base_link`` [m]; non-finite rows are ignored.
            dt_s: control period [s] (> 0): the command is held this long.
            twist_prev: (3,) the previous command; when given, the output also respects the
                acceleration limits from it (and the budgets keep it feasible). None: only the
                speed limits, as if starting from rest.

        Returns:
            The :class:`SafetyResult`; its twist is always finite and within the base limits.
        """
        if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not dt_s > 0.0 \
                or not math.isfinite(dt_s):
            raise InputError(f"dt_s = {dt_s!r}: must be a finite number of seconds > 0")
        u_in = np.asarray(twist_base, dtype=np.float64).reshape(-1)
        if u_in.shape != (3,):
            raise InputError(f"twist_base has shape {u_in.shape}: must be (3,)")
        prev = None if twist_prev is None else np.asarray(twist_prev, dtype=np.float64).reshape(-1)
        if prev is not None and (prev.shape != (3,) or not np.isfinite(prev).all()):
            raise InputError(f"twist_prev = {twist_prev!r}: must be 3 finite numbers")
        pts = np.asarray(points_base, dtype=np.float64)
        if pts.size == 0:
            pts = np.zeros((0, 2))
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InputError(f"points_base has shape {pts.shape}: must be (N, 2)")
        finite = np.isfinite(pts)
        if not finite.all():
            pts = pts[finite[:, 0] & finite[:, 1]]
        seen = [self._body_points(pts, body) for body in self.bodies]
        clearance = min((float(s.distance.min()) for s in seen if s.distance.size), default=math.inf)

        if not self.params.enabled:
            u = u_in.copy() if np.isfinite(u_in).all() else np.zeros(3)
            return SafetyResult(u, u.copy(), 1.0, 0.0, clearance, "ok", 0, 0)

        if not np.isfinite(u_in).all():
            u_in = np.zeros(3) if prev is None else controlled_stop_twist(prev, dt_s, self.limits)
        if prev is None:
            u_ref = base_speed_scale(u_in, self.limits) * u_in
            influence = self.influence_distance_m(dt_s)
        else:
            u_ref = limit_base_twist(u_in, prev, dt_s, self.limits).value
            # Whatever this step commands lies within one step of acceleration from prev.
            influence = self.influence_distance_m(
                dt_s, math.hypot(prev[0], prev[1]) + self.limits.base_accel_mps2 * dt_s,
                abs(prev[2]) + self.limits.base_yaw_accel_radps2 * dt_s)

        for s in seen:
            s.restrict(influence + 0.05)  # the verification never looks farther than this
        parts = []
        for s, radius in zip(seen, self._radii, strict=True):
            P, local = s.within(influence)
            if P.shape[0]:
                parts.append(Candidates.of_points(P, local, s.body.half_extents_m, s.body.yaw_rad,
                                                  radius, self.params.d_stop_m))
        n_points = sum(p.n_x.shape[0] for p in parts)
        u, feasible, n_active = u_ref, True, 0
        if parts:
            u, feasible, n_active = self._apply_rows(Candidates.stack(parts), u_ref, prev, dt_s)
        u, verified = self._verify(u, prev, seen, clearance, dt_s)

        W = self._W
        w_ref = float(np.linalg.norm(W * u_ref))
        reduction = float(np.linalg.norm(W * (u - u_ref)))
        scale = 1.0 if w_ref <= 1e-12 else min(1.0, float(np.linalg.norm(W * u)) / w_ref)
        state: SafetyState = "ok"
        if reduction > 1e-9:
            stop = self.params.stop_speed_mps
            at_rest = math.hypot(u[0], u[1]) <= stop and abs(u[2]) * W[2] <= stop
            state = "stopped" if at_rest else "slowing"
        return SafetyResult(u.copy(), u_ref.copy(), scale, reduction, clearance, state, n_active,
                            n_points, feasible and verified)

    # ----------------------------------------------------------------------------------------------
    def _body_points(self, pts: FloatArray, body: BodyRectangle) -> _BodyPoints:
        """The points that are not artefacts (deeper inside than ``max_penetration_m``)."""
        local = pts
        if body.center_xy_m != (0.0, 0.0) or body.yaw_rad != 0.0:
            c, s = math.cos(body.yaw_rad), math.sin(body.yaw_rad)
            local = (pts - np.asarray(body.center_xy_m)) @ np.array([[c, -s], [s, c]])
        qx = np.abs(local[:, 0]) - body.half_extents_m[0]
        qy = np.abs(local[:, 1]) - body.half_extents_m[1]
        ox, oy = np.maximum(qx, 0.0), np.maximum(qy, 0.0)
        d = np.sqrt(ox * ox + oy * oy) + np.minimum(np.maximum(qx, qy), 0.0)
        # Over a body that is above what it covers (the board), a point closer than half of d_stop
        # came from under it: the rows and the verification keep a point that approaches from
        # outside at 0.75 d_stop or more, so only an obstacle lower than the body gets that close.
        real = d > (0.5 * self.params.d_stop_m if body.above_what_is_inside
                    else -self.params.max_penetration_m)
        if real.all():
            return _BodyPoints(body, pts, local, d)
        return _BodyPoints(body, pts[real], local[real], d[real])

    def _apply_rows(self, cand: Candidates, u_ref: FloatArray, prev: FloatArray | None,
                    dt_s: float) -> tuple[FloatArray, bool, int]:
        """The request, or the QP solution when a row is violated: (twist, feasible, n_active)."""
        rows = BudgetRows(cand, u_ref, prev, self._a, self._alpha, max(self.params.delay_s, dt_s),
                          dt_s, self.params.yaw_budget_fraction)
        lim = self.limits
        k = rows.choose(u_ref)
        A, b, point_of_row = rows.rows(k, lim.base_speed_mps, lim.base_yaw_rate_radps)
        if not float(np.max(A @ u_ref - b)) > 1e-9:
            return u_ref, True, 0
        u, feasible, active = self._solve(u_ref, A, b, prev, dt_s)
        # A point near a corner may be certified by several bounds; the one with the most room at
        # the request can be a poor choice at the solution (e.g. the rounded corner against a wall
        # the base slides along): choose again there and re-solve while the choice changes. A row
        # depends on its own point only, so when no active row changed and the solution meets the
        # new rows, it is still optimal (same KKT point) and the re-solve is skipped.
        for _ in range(_RECHOOSE):
            k_again = rows.choose(u)
            changed = k_again != k
            if not changed.any():
                break
            A2, b2, rows2 = rows.rows(k_again, lim.base_speed_mps, lim.base_yaw_rate_radps)
            lin_active = [i for i in active if i < A.shape[0] - 2]
            yaw_active = [i - (A.shape[0] - 2) for i in active if i >= A.shape[0] - 2]
            same = (not changed[point_of_row[lin_active]].any()
                    and all(b2[-2 + j] == b[-2 + j] for j in yaw_active)
                    and bool(np.all(A2 @ u <= b2 + 1e-9)))
            k, A, b, point_of_row = k_again, A2, b2, rows2
            if same:
                break
            u, feasible, active = self._solve(u_ref, A, b, prev, dt_s)
        # Guard (identity up to rounding: the QP kept the 16-gons inside the discs).
        u = limit_base_twist(u, prev, dt_s, lim).value if prev is not None else base_speed_scale(u, lim) * u
        return u, feasible, len(active)

    def _hard_rows(self, prev: FloatArray | None, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """Speed limits and, from ``prev``, acceleration limits as rows ``A u ≤ b``."""
        lim = self.limits
        n = _POLYGON_SIDES
        if prev is None:
            return _POLY_ROWS, np.full(n, lim.base_speed_mps * _COS_POLY)
        b = np.empty(2 * n + 2)
        b[:n] = lim.base_speed_mps * _COS_POLY
        b[n:2 * n] = _POLY_NORMALS @ prev[:2] + lim.base_accel_mps2 * dt_s * _COS_POLY
        b[-2] = prev[2] + lim.base_yaw_accel_radps2 * dt_s
        b[-1] = -prev[2] + lim.base_yaw_accel_radps2 * dt_s
        return _HARD_ROWS, b

    def _solve(self, u_ref: FloatArray, A: FloatArray, b: FloatArray, prev: FloatArray | None,
               dt_s: float) -> tuple[FloatArray, bool, list[int]]:
        """The weighted projection onto the obstacle rows and the speed/acceleration limits.

        From ``prev``, a row that cannot be met within one step is replaced by braking toward it
        at the assumed deceleration (its approach speed falls by ``a dt``, the yaw rate by
        ``α dt``); by the budgets this never binds while the previous command was safe.

        Returns:
            (twist, whether every row was met, indices of the obstacle rows in the active set).
        """
        A_hard, b_hard = self._hard_rows(prev, dt_s)
        Winv = 1.0 / self._W
        m = A.shape[0]
        b_eff = b
        relaxed = False
        if prev is not None:
            brake = np.where(A[:, 2] != 0.0, self._alpha, self._a) * dt_s
            b_eff = np.maximum(b, A @ prev - brake)
            relaxed = bool(np.any(b_eff > b + 1e-12))
        res = project_onto_polyhedron(self._W * u_ref, np.vstack([A, A_hard]) * Winv,
                                      np.concatenate([b_eff, b_hard]))
        if res.feasible:
            u = res.z * Winv
            met = not relaxed or bool(np.all(A @ u <= b + 1e-6))
            return u, met, [i for i in res.active if i < m]
        # Least violation: one slack σ ≥ 0 on every obstacle row, weighted heavily.
        A_slack = np.zeros((m + A_hard.shape[0] + 1, 4))
        A_slack[:m, :3] = A * Winv
        A_slack[:m, 3] = -1.0 / _SLACK_WEIGHT
        A_slack[m:-1, :3] = A_hard * Winv
        A_slack[-1, 3] = -1.0
        res = project_onto_polyhedron(np.append(self._W * u_ref, 0.0), A_slack,
                                      np.concatenate([b_eff, b_hard, [0.0]]))
        if res.feasible:
            return res.z[:3] * Winv, False, [i for i in res.active if i < m]
        if prev is None:
            return np.zeros(3), False, []
        return controlled_stop_twist(prev, dt_s, self.limits), False, []

    def _verify(self, u: FloatArray, prev: FloatArray | None, seen: list[_BodyPoints],
                clearance: float, dt_s: float) -> tuple[FloatArray, bool]:
        """Check ``u`` by its braking maneuver; if it fails, back off toward ``brake(prev)``.

        The maneuver must keep ``0.75 d_stop`` (or the present clearance if that is smaller: then
        the base may move but not get closer). ``brake(prev)`` continues the maneuver verified one
        period ago, so it is safe whenever that one was: it is the answer of last resort.

        Returns:
            (twist, whether a verified twist was found).
        """
        hold = max(self.params.delay_s, dt_s)
        decel, yaw_decel = self._decel, self._alpha
        threshold = min(_VERIFY_FRACTION * self.params.d_stop_m, clearance - 1e-4)
        reach = (float(stopping_distance(math.hypot(u[0], u[1]), decel, hold))
                 + self._radius * float(stopping_distance(abs(u[2]), yaw_decel, hold)))
        near = [(s.body, s.within(threshold + reach + 0.05)[0]) for s in seen]
        near = [(body, P) for body, P in near if P.shape[0]]
        if not near:
            return u, True

        def safe(twist: FloatArray) -> bool:
            return all(backup_clearance(twist, P, body.half_extents_m, dt_s, hold, decel, yaw_decel,
                                        body.center_xy_m, body.yaw_rad, threshold) >= threshold
                       for body, P in near)

        if safe(u):
            return u, True
        fallback = np.zeros(3) if prev is None else brake_once(prev, dt_s, decel, yaw_decel)
        if not safe(fallback):
            return fallback, False
        lo, hi = 0.0, 1.0  # the largest safe fraction of the way from the fallback to u
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if safe(fallback + mid * (u - fallback)):
                lo = mid
            else:
                hi = mid
        return fallback + lo * (u - fallback), True
