"""Footprint-aware safety filter on the base twist: the base can always brake before ``d_stop``.

The thesis' repulsion (6.1) is a bounded force, so a strong enough pull overcomes it. This filter
sits after the IK and before the commands and makes "no collision, independent of the human input"
true for the base footprint and the points it is given (scan points and remembered obstacle cells,
``base_link`` coordinates), whatever the obstacle model. docs/safety.md has the derivation.

One call:

1. The request is brought within the speed limits and, from the previous command, the
   acceleration limits (direction-preserving, :mod:`loadshare.safety.limits`).
2. **Rows** (:mod:`loadshare.safety.bounds`): per point a clearance bound and a braking budget
   give linear constraints on the twist that keep the base able to stop before ``d_stop``, braking
   at ``a = min(decel, base_accel) · cos(π/16) / √2`` and ``α = min(yaw_decel, base_yaw_accel)``
   after ``τ = max(delay_s, dt)``. (The filter keeps every change inside the 16-gon inscribed in the
   acceleration disc, and two perpendicular faces may have to brake at once: hence the factors.)
   Motion along or away from every point leaves every row inactive and passes untouched; rotation
   toward a point is limited by the yaw deceleration, so yaw slows near walls.
3. When a row is violated, **the QP** ``min ‖W(u − u_ref)‖²``, ``W = diag(1, 1, yaw_weight_m)``,
   over the rows, the speed limit and the acceleration limit from the previous command, is solved
   exactly (:mod:`loadshare.safety.qp`); the bound of a point is chosen again at the solution and
   the QP re-solved while the choice changes. A row the previous command cannot meet within one step
   (a point appeared inside its braking distance, a moving obstacle) is replaced by braking toward
   it at the assumed deceleration.
4. **Verification** (:mod:`loadshare.safety.backup`): the result's braking maneuver must keep the
   clearance ≥ ``0.75 d_stop`` (or, if already closer, the present clearance); otherwise the filter
   backs off toward the previous command braked once, which continues the maneuver verified one
   period ago. The rows are a first-order model; this closes the gap to a guarantee for static
   points.

``enabled = False`` is an exact pass-through, to reproduce the thesis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare._blas_kernels import max_row_excess
from loadshare.arrays import all_finite
from loadshare.errors import InputError
from loadshare.io_types import FloatArray, StatusCode
from loadshare.params import LimitsParams, SafetyParams
from loadshare.safety import _daqp_binding
from loadshare.safety._filter_kernels import (
    bodies_table,
    gather_rows_in_frames,
    hard_rows,
    influence_distance,
    positive_indices,
    rechoose,
    solve_inputs,
    verify_command,
)
from loadshare.safety._filter_step_kernels import (
    N_CONSTS,
    STAGE_PYTHON,
    STAGE_QP,
    filter_finish,
    filter_prepare,
    filter_step,
)
from loadshare.safety.backup import COARSE_SAMPLES, MAX_SAMPLES, MAX_STEPS
from loadshare.safety.bounds import FACE_BONUS
from loadshare.safety.limits import (
    base_speed_scale,
    controlled_stop_twist,
    limit_base_twist,
    limited_base_twist,
)
from loadshare.safety.qp import project_onto_polyhedron, solve_prepared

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
_NO_ROWS = np.zeros(0, dtype=np.intp)  # no obstacle row active
_DECIMATION_CELL_M = 0.01  # [m] grid of the point decimation
_DECIMATE_ABOVE = 64  # points: fewer are used as they are
_ZERO3 = np.zeros(3)  # read only: the placeholder of an absent twist in the compiled calls
_NO_MULTIPLIERS = np.zeros(0)  # read only: no QP solved
_STATES: tuple[SafetyState, ...] = ("ok", "slowing", "stopped")  # filter_finish's state codes
_STATE_CODES: dict[str, StatusCode] = {
    "ok": StatusCode.OK,
    "slowing": StatusCode.SLOWING_FOR_OBSTACLE,
    "stopped": StatusCode.STOPPED_FOR_OBSTACLE,
}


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
class _Seen:
    """The points of one call that are not artefacts, near each body (what the verification sees).

    A dense scan puts a point every 2–5 mm near the robot, and rows from points a few millimetres
    apart are the same constraint: above ``_DECIMATE_ABOVE`` points one is kept per grid cell, cells
    1 cm within 0.2 m of the body and doubling with every doubling of the clearance beyond (at most
    8 cm). A dropped point lies within the cell diagonal of a kept one, under 1.4 cm where it
    matters (near a stop, inside the margin between ``d_stop`` and the verified clearance) and under
    about 10 % of its clearance farther out, where it only sets how early the braking starts. Along
    a wall parallel to a face the face-line bounds of the kept points are exactly those of the
    dropped ones.
    """

    clearance: float  # smallest clearance of all points to any body [m] (inf: none)
    points: FloatArray  # (K, 3) base_link x, y and signed clearance to its body [m], body after
    #                     body, each restricted and decimated
    offsets: NDArray[np.intp]  # (bodies + 1,) body b's points are [offsets[b], offsets[b + 1])


@dataclass
class _Rows:
    """The bounds of the points near the bodies at one call and the rows of the chosen ones
    (``gather_rows``): ``A u ≤ b``, the last two rows on the yaw rate."""

    state: FloatArray  # (12, M, 4) candidates, budgets, allowed (planes _filter_kernels.N_X … ALLOWED)
    k: NDArray[np.intp]  # (M,) the chosen bound of every point
    A: FloatArray  # (L + 2, 3)
    b: FloatArray  # (L + 2,)
    point_of_row: NDArray[np.intp]  # (L,) the point of every linear row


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
        self._Winv = 1.0 / self._W
        self._W_floats = (1.0, 1.0, float(params.yaw_weight_m))
        self._b_speed = np.full(_POLYGON_SIDES, limits.base_speed_mps * _COS_POLY)
        # the compiled calls' constants (_filter_step_kernels.C_* and I_*, in that order)
        self._consts = np.array([
            limits.base_speed_mps, limits.base_yaw_rate_radps, limits.base_accel_mps2,
            limits.base_yaw_accel_radps2, params.delay_s, params.d_stop_m, self._a, self._alpha,
            self._decel, params.yaw_budget_fraction, _COS_POLY, params.stop_speed_mps,
            _DECIMATION_CELL_M, _VERIFY_FRACTION], dtype=np.float64)
        assert self._consts.size == N_CONSTS
        self._ints = np.array([_DECIMATE_ABOVE, MAX_STEPS, COARSE_SAMPLES, MAX_SAMPLES, _BISECTIONS],
                              dtype=np.int64)

    def set_extra_bodies(self, extra_bodies: tuple[BodyRectangle, ...]) -> None:
        """Replace the rectangles kept clear besides the footprint (e.g. the board and the arm at
        this cycle's pose relative to the base)."""
        shapes = np.array([(*b.half_extents_m, *b.center_xy_m, b.yaw_rad) for b in extra_bodies],
                          dtype=np.float64).reshape(-1, 5)
        self.set_extra_shapes(shapes,
                              np.array([b.above_what_is_inside for b in extra_bodies], dtype=bool))

    def set_extra_shapes(self, shapes: FloatArray, above_inside: NDArray[np.bool_]) -> None:
        """:meth:`set_extra_bodies` from arrays: ``shapes`` (k, 5) float64, one row per rectangle
        (hx, hy, cx, cy, yaw) [m, rad] in ``base_link``, and ``above_inside`` (k,) bool (the
        rectangle is above what is inside its outline, as the board). The controller's hot path:
        nothing is checked."""
        self._shapes, self._above_inside = shapes, above_inside
        # The compiled loops' view of the bodies (_filter_kernels.BODY_* columns) and, for each body
        # moved or turned on the base, the offset and rotation that give the points in its frame.
        # Over a body that is above what it covers (the board), a point closer than half of d_stop
        # came from under it: the rows and the verification keep a point that approaches from
        # outside at 0.75 d_stop or more, so only an obstacle lower than the body gets that close.
        hx, hy = self._footprint.half_extents_m
        self._bodies_table, self._frames, self._radius = bodies_table(
            hx, hy, shapes, above_inside, 0.5 * self.params.d_stop_m,
            -self.params.max_penetration_m)

    @property
    def bodies(self) -> tuple[BodyRectangle, ...]:
        """The rectangles kept clear: the footprint, then the extra bodies."""
        extra = tuple(
            BodyRectangle((float(r[0]), float(r[1])), (float(r[2]), float(r[3])), float(r[4]),
                          above_what_is_inside=bool(a))
            for r, a in zip(self._shapes, self._above_inside, strict=True))
        return (self._footprint, *extra)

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
        return influence_distance(v, w, self._a, self._alpha, tau, self._radius,
                                  self.params.d_stop_m)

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
        pts = np.ascontiguousarray(pts)  # the compiled loops skip non-finite rows
        return self.filter_checked(u_in, pts, dt_s, prev)

    def filter_checked(self, u_in: FloatArray, pts: FloatArray, dt_s: float,
                       prev: FloatArray | None) -> SafetyResult:
        """:meth:`filter` for inputs already in the form it checks them into: ``u_in`` a float64
        (3,) array (non-finite entries still mean "stop"), ``pts`` a C-contiguous float64 (N, 2)
        array, ``dt_s`` a finite float > 0 and ``prev`` None or a finite float64 (3,) array. The
        controller's hot path (its inputs are built that way each cycle); nothing is checked
        again, so anything else is undefined here: call :meth:`filter`."""
        if not self.params.enabled:
            clearance = self._seen(pts, -math.inf, -math.inf, None, None, dt_s)[0].clearance
            u = u_in.copy() if np.isfinite(u_in).all() else np.zeros(3)
            return SafetyResult(u, u.copy(), 1.0, 0.0, clearance, "ok", 0, 0)

        if not all_finite(u_in):
            u_in = np.zeros(3) if prev is None else controlled_stop_twist(prev, dt_s, self.limits)
        if prev is not None:  # every controller cycle (the first prev is zero): two compiled calls
            result = self._filter_from_prev(u_in, pts, float(dt_s), prev)
            if result is not None:
                return result
        return self._filter_in_python(u_in, pts, dt_s, prev)

    def _filter_from_prev(self, u_in: FloatArray, pts: FloatArray, dt_s: float,
                          prev: FloatArray) -> SafetyResult | None:
        """:meth:`_filter_in_python` of a finite ``u_in`` and ``prev`` in two compiled calls around
        daqp (:mod:`~loadshare.safety._filter_step_kernels`), the same floats to the bit; None for
        what those calls leave to it (a second re-choice of the bounds, the least-violation QP).
        Where daqp's C solver is bound (:data:`~loadshare.safety._daqp_binding.AVAILABLE`), the
        two calls and daqp are one compiled call (``filter_step``)."""
        if _daqp_binding.AVAILABLE:
            (done, u, u_ref, scale, reduction, clearance, code, n_active, n_points,
             ok) = filter_step(u_in, prev, pts, self._frames, self._bodies_table, self._radius,
                               dt_s, self._consts, self._ints, FACE_BONUS, _POLY_NORMALS,
                               _POLY_ROWS, _HARD_ROWS, self._b_speed, self._W,
                               _daqp_binding.SETTINGS)
            if not done:
                return None
            return SafetyResult(u, u_ref, scale, reduction, clearance, _STATES[code], n_active,
                                n_points, ok)
        (u_ref, clearance, seen, index, state, A, b, stage, qp_rows, vec,
         relaxed) = filter_prepare(u_in, prev, pts, self._frames, self._bodies_table, self._radius,
                                   dt_s, self._consts, self._ints, FACE_BONUS, _POLY_NORMALS,
                                   _POLY_ROWS, _HARD_ROWS, self._b_speed, self._W)
        if stage == STAGE_PYTHON:
            return None
        solved, z, lam = False, _ZERO3, _NO_MULTIPLIERS
        if stage == STAGE_QP:
            n_all = qp_rows.shape[0]
            solved, z, lam, _ = solve_prepared(vec[:3], qp_rows, vec[3:3 + n_all])
            if not solved:
                return None
        done, u, feasible, n_active, verified, scale, reduction, code = filter_finish(
            solved, z, lam, relaxed, u_ref, A, b, state, index, prev, seen, self._bodies_table,
            self._radius, clearance, dt_s, self._consts, self._ints, FACE_BONUS, self._W)
        if not done:
            return None
        return SafetyResult(u, u_ref, scale, reduction, clearance, _STATES[code], n_active,
                            state.shape[1], feasible and verified)

    def _filter_in_python(self, u_in: FloatArray, pts: FloatArray, dt_s: float,
                          prev: FloatArray | None) -> SafetyResult:
        """:meth:`filter_checked` with a finite ``u_in``, step by step: the path without a
        previous command and of what :meth:`_filter_from_prev` leaves to it."""
        if prev is None:
            u_ref = base_speed_scale(u_in, self.limits) * u_in
            influence = self.influence_distance_m(dt_s)
        else:
            u_ref = limited_base_twist(u_in, prev, float(dt_s), self.limits)  # both finite
            # Whatever this step commands lies within one step of acceleration from prev.
            influence = self.influence_distance_m(
                dt_s, math.hypot(prev[0], prev[1]) + self.limits.base_accel_mps2 * dt_s,
                abs(prev[2]) + self.limits.base_yaw_accel_radps2 * dt_s)

        # the verification never looks farther than influence + 0.05
        seen, rows = self._seen(pts, influence + 0.05, influence, u_ref, prev, dt_s)
        n_points = 0 if rows is None else rows.state.shape[1]
        u, feasible, n_active = u_ref, True, 0
        if rows is not None:
            u, feasible, n_active = self._apply_rows(rows, u_ref, prev, dt_s)
        u, verified = self._verify(u, prev, seen, dt_s)

        # ‖W u_ref‖, ‖W (u − u_ref)‖, ‖W u‖ in plain floats (the arithmetic of np.linalg.norm)
        w0, w1, w2 = self._W_floats
        x, y, z = u.tolist()
        rx, ry, rz = u_ref.tolist()
        w_ref = _norm3(w0 * rx, w1 * ry, w2 * rz)
        reduction = _norm3(w0 * (x - rx), w1 * (y - ry), w2 * (z - rz))
        scale = 1.0 if w_ref <= 1e-12 else min(1.0, _norm3(w0 * x, w1 * y, w2 * z) / w_ref)
        state: SafetyState = "ok"
        if reduction > 1e-9:
            stop = self.params.stop_speed_mps
            at_rest = math.hypot(x, y) <= stop and abs(z) * w2 <= stop
            state = "stopped" if at_rest else "slowing"
        return SafetyResult(u.copy(), u_ref.copy(), scale, reduction, seen.clearance, state, n_active,
                            n_points, feasible and verified)

    # ----------------------------------------------------------------------------------------------
    def _seen(self, pts: FloatArray, restrict_m: float, influence_m: float, u_ref: FloatArray | None,
              prev: FloatArray | None, dt_s: float) -> tuple[_Seen, _Rows | None]:
        """The points that are not artefacts (deeper inside than ``max_penetration_m``; see
        ``set_extra_bodies`` for the board), of those the ones closer than ``restrict_m`` to each
        body, decimated (see :class:`_Seen`), and the rows of those closer than ``influence_m`` at
        ``u_ref`` (None: no point is that close, or no ``u_ref``)."""
        lim = self.limits
        has_prev = prev is not None
        # one compiled call: each moved body's points (pts − c) @ R in numpy's rounding, then rows
        clearance, seen_points, index, state, A, b = gather_rows_in_frames(
            pts, self._frames, self._bodies_table, float(restrict_m), float(influence_m),
            self.params.d_stop_m, _DECIMATE_ABOVE, _DECIMATION_CELL_M,
            _ZERO3 if u_ref is None else u_ref, has_prev, _ZERO3 if prev is None else prev, self._a,
            self._alpha, max(self.params.delay_s, dt_s), float(dt_s), FACE_BONUS,
            self.params.yaw_budget_fraction, lim.base_speed_mps, lim.base_yaw_rate_radps)
        nb1 = self._bodies_table.shape[0] + 1
        seen = _Seen(clearance, seen_points, index[:nb1])
        m = state.shape[1]
        if u_ref is None or m == 0:
            return seen, None
        return seen, _Rows(state, index[nb1:nb1 + m], A, b, index[nb1 + m:])

    def _apply_rows(self, rows: _Rows, u_ref: FloatArray, prev: FloatArray | None,
                    dt_s: float) -> tuple[FloatArray, bool, int]:
        """The request, or the QP solution when a row is violated: (twist, feasible, n_active)."""
        lim = self.limits
        k, A, b, point_of_row = rows.k, rows.A, rows.b, rows.point_of_row
        if not max_row_excess(A, b, u_ref) > 1e-9:  # np.max(A @ u_ref − b), to the bit, compiled
            return u_ref, True, 0
        u, feasible, active = self._solve(u_ref, A, b, prev, dt_s)
        # A point near a corner may be certified by several bounds; the one with the most room at
        # the request can be a poor choice at the solution (e.g. the rounded corner against a wall
        # the base slides along): choose again there and re-solve while the choice changes. A row
        # depends on its own point only, so when no active row changed and the solution meets the
        # new rows, it is still optimal (same KKT point) and the re-solve is skipped.
        tau = max(self.params.delay_s, dt_s)
        for _ in range(_RECHOOSE):
            index, any_changed, A2, b2 = rechoose(
                rows.state, FACE_BONUS, u, k, self._a, self._alpha, tau,
                self.params.yaw_budget_fraction, lim.base_speed_mps, lim.base_yaw_rate_radps)
            if not any_changed:
                break
            m = k.size
            k_again, changed, rows2 = index[:m], index[m:2 * m], index[2 * m:]
            n_lin = A.shape[0] - 2
            lin_active = active[active < n_lin]
            yaw_active = (active[active >= n_lin] - n_lin).tolist()
            same = (not changed[point_of_row[lin_active]].any()
                    and all(b2[-2 + j] == b[-2 + j] for j in yaw_active)
                    and bool(np.all(A2 @ u <= b2 + 1e-9)))
            k, A, b, point_of_row = k_again, A2, b2, rows2
            if same:
                break
            u, feasible, active = self._solve(u_ref, A, b, prev, dt_s)
        # Guard (identity up to rounding: the QP kept the 16-gons inside the discs).
        if prev is None:
            u = base_speed_scale(u, lim) * u
        elif all_finite(u):
            u = limited_base_twist(u, prev, float(dt_s), lim)
        else:
            u = limit_base_twist(u, prev, dt_s, lim).value  # raises, as it always did
        return u, feasible, int(active.size)

    def _hard_rows(self, prev: FloatArray | None, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """Speed limits and, from ``prev``, acceleration limits as rows ``A u ≤ b`` (compiled)."""
        return hard_rows(_ZERO3 if prev is None else prev, prev is not None,
                         *self._hard_inputs(dt_s))

    def _hard_inputs(self, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                                 float, float, float]:
        """The constant rows and the bounds of :func:`~._filter_kernels.hard_rows` at ``dt_s``."""
        lim = self.limits
        return (_POLY_NORMALS, _POLY_ROWS, _HARD_ROWS, self._b_speed,
                lim.base_speed_mps * _COS_POLY, lim.base_accel_mps2 * dt_s * _COS_POLY,
                lim.base_yaw_accel_radps2 * dt_s)

    def _solve(self, u_ref: FloatArray, A: FloatArray, b: FloatArray, prev: FloatArray | None,
               dt_s: float) -> tuple[FloatArray, bool, NDArray[np.intp]]:
        """The weighted projection onto the obstacle rows and the speed/acceleration limits.

        From ``prev``, a row that cannot be met within one step is replaced by braking toward it
        at the assumed deceleration (its approach speed falls by ``a dt``, the yaw rate by
        ``α dt``); by the budgets this never binds while the previous command was safe.

        Returns:
            (twist, whether every row was met, indices of the obstacle rows in the active set).
        """
        Winv = self._Winv
        m = A.shape[0]
        # one compiled call: the hard rows (_hard_rows), A @ prev and qp_inputs, to the bit
        rows, vec, relaxed, infeasible = solve_inputs(
            A, b, _ZERO3 if prev is None else prev, prev is not None, *self._hard_inputs(dt_s),
            self._W, u_ref, self._alpha * dt_s, self._a * dt_s)
        n_all = rows.shape[0]
        if not infeasible:
            solved, z, lam, _ = solve_prepared(vec[:3], rows, vec[3:3 + n_all])
            if solved:
                u = z * Winv
                met = not relaxed or bool(np.all(A @ u <= b + 1e-6))
                return u, met, positive_indices(lam, m)  # np.flatnonzero(lam[:m] > 0), compiled
        b_eff = vec[3 + n_all:3 + n_all + m]
        A_hard, b_hard = self._hard_rows(prev, dt_s)
        # Least violation: one slack σ ≥ 0 on every obstacle row, weighted heavily.
        A_slack = np.zeros((m + A_hard.shape[0] + 1, 4))
        A_slack[:m, :3] = A * Winv
        A_slack[:m, 3] = -1.0 / _SLACK_WEIGHT
        A_slack[m:-1, :3] = A_hard * Winv
        A_slack[-1, 3] = -1.0
        res = project_onto_polyhedron(np.append(self._W * u_ref, 0.0), A_slack,
                                      np.concatenate([b_eff, b_hard, [0.0]]))
        if res.feasible:
            active = np.array(res.active, dtype=np.intp)
            return res.z[:3] * Winv, False, active[active < m]
        if prev is None:
            return np.zeros(3), False, _NO_ROWS
        return controlled_stop_twist(prev, dt_s, self.limits), False, _NO_ROWS

    def _verify(self, u: FloatArray, prev: FloatArray | None, seen: _Seen,
                dt_s: float) -> tuple[FloatArray, bool]:
        """Check ``u`` by its braking maneuver; if it fails, back off toward ``brake(prev)``.

        The maneuver must keep ``0.75 d_stop`` (or the present clearance if that is smaller: then
        the base may move but not get closer). ``brake(prev)`` continues the maneuver verified one
        period ago, so it is safe whenever that one was: it is the answer of last resort. (A
        compiled loop: the points closer than the threshold plus the maneuver's reach, and per
        trial twist :func:`~loadshare.safety.backup.backup_clearance` of every body; the largest
        safe fraction of the way from the fallback to ``u`` by ``_BISECTIONS`` halvings.)

        Returns:
            (twist, whether a verified twist was found).
        """
        # one compiled call: the threshold, the maneuver's reach, the fallback and the check
        return verify_command(
            u, _ZERO3 if prev is None else prev, prev is not None, seen.points, seen.offsets,
            self._bodies_table, _VERIFY_FRACTION, self.params.d_stop_m, float(seen.clearance),
            self._radius, float(dt_s), max(self.params.delay_s, dt_s), self._decel, self._alpha,
            MAX_STEPS, COARSE_SAMPLES, MAX_SAMPLES, _BISECTIONS)


def _norm3(x: float, y: float, z: float) -> float:
    """The Euclidean norm of (x, y, z), summed in order as ``np.linalg.norm`` of a 3-vector does."""
    return math.sqrt(x * x + y * y + z * z)
