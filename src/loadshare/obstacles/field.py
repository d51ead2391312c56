"""Footprint-aware obstacle field: a smooth barrier potential of the clearance, with torque.

The thesis force (6.1) is the gradient of a grid cost at the robot's centre point. This model
replaces it (``obstacle.model: field``) with the gradient of a potential of the *footprint*
clearance, float64 throughout:

* d_i: signed distance from the rotated base rectangle (and, optionally, the carried board's
  rectangle) to obstacle point i, from :func:`loadshare.footprint.rectangle_signed_distance`;
  a remembered point of confidence c counts as ``(1 − c)·memory_fade_m`` farther away.
* The barrier of one clearance, C¹, zero with zero slope at the influence distance d0 and
  saturated at contact: ``U(d) = F0·d0/(p+1)·t^(p+1)`` with ``t = 1 − d/d0`` on [0, d0), and
  ``U(d) = F0·(d0/(p+1) − d)`` below 0. Its force ``−U'(d) = F0·t^p`` never exceeds F0: the
  field shapes the motion, the hard safety layer (issue 5) guarantees it.
* The points blended by tapered soft-min weights ``m_i = s(d_i)·exp(−d_i/τ)`` with
  ``s(d) = (1 − (d/d_c)²)²`` up to the cutoff ``d_c = 2·d0`` (0 beyond), and
  ``U_total = Σ m_i U(d_i) / Σ m_i`` (0 when no point is within d0). Points at about the same
  clearance share the weight, so in a symmetric passage the two walls' pushes cancel smoothly on
  the centre line instead of the nearest wall switching sides; one obstacle gives exactly U of its
  clearance however many points describe it; points beyond d_c carry no weight, so U does not
  depend on which far points happen to be passed in. τ (``temperature_m``) sets how softly the
  nearest obstacle takes over; the taper is flat near contact so it hardly stiffens that switch.
* The analytic gradient with respect to the base pose q = (x, y, yaw) in ``odom``:
  ``∂U/∂q = Σ_i [w_i U'(d_i) + (∂m_i/∂d_i)(U(d_i) − U_total)/Σ m] ∂d_i/∂q`` with
  ``w = m/Σ m``, ``∂m/∂d = exp(−d/τ)(s'(d) − s(d)/τ)``. The wrench on the base is ``−∂U/∂q``
  rotated into ``base_link``: (fx, fy) and the torque τ_z that enters the yaw row of (6.3).
* The output low-passed (``lowpass_cutoff_hz``) and rate-limited per control step; the safety
  filter works on the raw scans and does not wait for it.

Per scan: :meth:`ObstacleField.update` keeps, for each rectangle, the points that can come within
d_c before the next scan. Per control step: :meth:`ObstacleField.query`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare import _numpy_blas
from loadshare.errors import InputError
from loadshare.io_types import FloatArray
from loadshare.obstacles._field_kernels import (
    F_CUT,
    F_D0,
    F_F0,
    F_HALF_LENGTH,
    F_HALF_WIDTH,
    F_HX,
    F_HY,
    F_IGNORE_INSIDE,
    F_INCLUDE_BOARD,
    F_LOWPASS_HZ,
    F_P,
    F_RATE_FORCE,
    F_RATE_TORQUE,
    F_SIZE,
    F_TAU,
    field_potential,
    field_terms,
    filter_output,
    select_points,
)
from loadshare.params import FieldParams


@dataclass(frozen=True)
class FieldResult:
    """The obstacle field at one control step.

    Attributes:
        wrench_obs: (3,) [N, N, N·m] (fx, fy, tau_z) on the base in ``base_link`` axes, low-passed
            and rate-limited: F_obs of (6.3), rows x, y, rz.
        wrench_raw: (3,) the same before filtering, −∇U_total in ``base_link`` axes.
        clearance_m: smallest signed distance of base and board to the kept points [m] (inf: none).
        clearance_base_m: of the base rectangle [m].
        clearance_board_m: of the board rectangle [m] (inf when the board is not included).
        potential_j: U_total [J].
        gradient_odom: (3,) ∂U_total/∂(x, y, yaw) of the base pose in ``odom`` [N, N, N·m].
        n_points: (rectangle, point) pairs within the blending cutoff.
    """

    wrench_obs: FloatArray
    wrench_raw: FloatArray
    clearance_m: float
    clearance_base_m: float
    clearance_board_m: float
    potential_j: float
    gradient_odom: FloatArray
    n_points: int


BLEND_CUTOFF = 2.0  # points beyond this many influence distances carry no soft-min weight


def barrier(d_m: FloatArray, params: FieldParams) -> tuple[FloatArray, FloatArray]:
    """The barrier potential of clearances and its derivative.

    Args:
        d_m: (N,) clearances [m] (negative: overlap).
        params: ``influence_m`` d0, ``contact_force_n`` F0, ``barrier_exponent`` p.

    Returns:
        U [J] and dU/dd [N], each (N,). C¹, with U(d0) = U'(d0) = 0 and U' = −F0 for d ≤ 0.
    """
    d0, f0, p = params.influence_m, params.contact_force_n, params.barrier_exponent
    t = np.clip(1.0 - d_m / d0, 0.0, 1.0)
    tp = t**p
    return f0 * d0 / (p + 1.0) * tp * t - f0 * np.minimum(d_m, 0.0), -f0 * tp


def _pose3(name: str, value: ArrayLike) -> FloatArray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape == (3,) and math.isfinite(float(a[0]) + float(a[1]) + float(a[2])):
        return a  # a finite sum has finite terms (an infinite one may be an overflow: checked below)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} = {np.asarray(value).tolist()}: must be 3 finite numbers "
                         "(x, y, yaw)")
    return a


class ObstacleField:
    """Smooth footprint-aware obstacle potential with force and torque (see the module docstring).

    Args:
        params: the field parameters.
        footprint_half_extents_m: (hx, hy) of the base rectangle, centred on ``base_link`` [m].
        board_length_m: length of the carried board from the grasp along its x axis [m].
    """

    def __init__(self, params: FieldParams,
                 footprint_half_extents_m: tuple[float, float] = (0.48, 0.40),
                 board_length_m: float = 0.9144) -> None:
        self.params = params
        self.half_extents_m = (float(footprint_half_extents_m[0]),
                               float(footprint_half_extents_m[1]))
        self.board_length_m = float(board_length_m)
        # the soft-min's sums in the compiled call (numpy's BLAS bound), else in numpy: one result
        self.compiled_sums = _numpy_blas.AVAILABLE
        p = params
        consts = np.zeros(F_SIZE)  # for field_step (the parameters are frozen)
        for index, value in ((F_HX, self.half_extents_m[0]), (F_HY, self.half_extents_m[1]),
                             (F_HALF_LENGTH, 0.5 * self.board_length_m),
                             (F_HALF_WIDTH, 0.5 * p.board_width_m),
                             (F_CUT, BLEND_CUTOFF * p.influence_m),
                             (F_IGNORE_INSIDE, p.ignore_inside_m), (F_D0, p.influence_m),
                             (F_F0, p.contact_force_n), (F_P, p.barrier_exponent),
                             (F_TAU, p.temperature_m), (F_LOWPASS_HZ, p.lowpass_cutoff_hz),
                             (F_RATE_FORCE, p.rate_limit_force_nps),
                             (F_RATE_TORQUE, p.rate_limit_torque_nmps),
                             (F_INCLUDE_BOARD, float(p.include_board))):
            consts[index] = value
        self._consts = consts
        self.reset()

    def reset(self) -> None:
        """Forget the points and the filter state."""
        self._points = np.zeros((0, 2))
        self._base_pts = np.zeros((0, 2))
        self._base_extra = np.zeros(0)
        self._board_pts = np.zeros((0, 2))
        self._board_extra = np.zeros(0)
        # (fx, fy, tau_z) low-passed ([:3]), then rate-limited ([3:]: the output)
        self._filt = np.zeros(6)

    # ------------------------------------------------------------------ per scan
    def update(self, points_odom: ArrayLike, pose_odom: ArrayLike,
               confidence: ArrayLike | None = None,
               board_pose_base: ArrayLike | None = None) -> int:
        """Take a new obstacle point set (current scans plus remembered cells, human masked).

        Keeps for the base (and the board) the points within its circumscribed radius plus the
        blending cutoff (2·``influence_m``) plus ``select_margin_m`` (the motion until the next
        scan).

        Args:
            points_odom: (N, 2) obstacle points in ``odom`` [m].
            pose_odom: (3,) base pose (x, y, yaw) [m, m, rad].
            confidence: (N,) in [0, 1] (1 = seen now); None: all 1.
            board_pose_base: (3,) board frame (x, y, yaw) in ``base_link`` (used when
                ``include_board``).

        Returns:
            The number of distinct points kept.
        """
        pose = _pose3("pose_odom", pose_odom)
        pts = np.asarray(points_odom, dtype=np.float64).reshape(-1, 2)
        conf = (np.ones(len(pts)) if confidence is None
                else np.asarray(confidence, dtype=np.float64).ravel())
        if conf.shape != (len(pts),):
            raise InputError(f"confidence = shape {conf.shape}: must be ({len(pts)},), one per point")
        reach = BLEND_CUTOFF * self.params.influence_m + self.params.select_margin_m
        has_board = False
        mid = (0.0, 0.0)
        r_board = 0.0
        if self.params.include_board and board_pose_base is not None:
            has_board = True
            bx, by, byaw = _pose3("board_pose_base", board_pose_base).tolist()
            half = 0.5 * self.board_length_m
            mx, my = bx + half * math.cos(byaw), by + half * math.sin(byaw)
            x, y, yaw = pose.tolist()
            c, s = math.cos(yaw), math.sin(yaw)
            mid = (x + (c * mx - s * my), y + (s * mx + c * my))
            r_board = math.hypot(half, 0.5 * self.params.board_width_m) + reach
        # a compiled loop over the points: finite ones, within either circle, with their fade
        (self._points, self._base_pts, self._base_extra, self._board_pts,
         self._board_extra) = select_points(
            np.ascontiguousarray(pts), np.ascontiguousarray(conf), float(self.params.memory_fade_m),
            float(pose[0]), float(pose[1]), math.hypot(*self.half_extents_m) + reach, has_board,
            float(mid[0]), float(mid[1]), r_board)
        return len(self._points)

    @property
    def points_odom(self) -> FloatArray:
        """(M, 2) the points kept by the last :meth:`update` [m]."""
        return self._points.copy()

    # ------------------------------------------------------------------ the potential
    def _evaluate(self, pose: FloatArray, board_pose_base: FloatArray | None
                  ) -> tuple[float, FloatArray, float, float, int]:
        """U_total, its pose gradient, the clearances (base, board) and the pairs used.

        One compiled call: per (rectangle, point) pair the signed distance of
        :func:`loadshare.footprint.rectangle_sd_local` and its gradient with respect to the base
        pose, for base and board, then the soft-min blend of the used pairs (see the module
        docstring) and its sums, rounded as numpy's (:func:`_field_kernels.field_potential`).
        Where numpy's BLAS is not bound (:data:`loadshare._numpy_blas.AVAILABLE`), the sums are
        numpy's own (:meth:`_numpy_sums`): the same result.
        """
        with_board = self.params.include_board and board_pose_base is not None and len(self._board_pts) > 0
        c, s = math.cos(pose[2]), math.sin(pose[2])
        bfx = bfy = cb = sb = lever_x = lever_y = 0.0
        if with_board:
            assert board_pose_base is not None
            bx, by, byaw = board_pose_base.tolist()
            cb, sb = math.cos(pose[2] + byaw), math.sin(pose[2] + byaw)
            bfx, bfy = pose[0] + c * bx - s * by, pose[1] + s * bx + c * by
            lever_x, lever_y = -s * bx - c * by, c * bx - s * by
        hx, hy = self.half_extents_m
        p = self.params
        args = (self._base_pts, self._base_extra, self._board_pts, self._board_extra, with_board,
                float(pose[0]), float(pose[1]), c, s, hx, hy, bfx, bfy, cb, sb,
                0.5 * self.board_length_m, 0.5 * p.board_width_m, lever_x, lever_y,
                BLEND_CUTOFF * p.influence_m, p.ignore_inside_m, p.influence_m, p.contact_force_n,
                p.barrier_exponent, p.temperature_m)
        if self.compiled_sums:
            return field_potential(*args)
        return self._numpy_sums(*field_terms(*args))

    @staticmethod
    def _numpy_sums(m: FloatArray, u: FloatArray, du: FloatArray, dm: FloatArray, g: FloatArray,
                    clear_base: float, clear_board: float
                    ) -> tuple[float, FloatArray, float, float, int]:
        """The soft-min's sums of :func:`_field_kernels.field_terms`' terms, in numpy (the code
        :func:`_field_kernels.field_potential` equals to the bit)."""
        if m.size == 0:
            return 0.0, np.zeros(3), clear_base, clear_board, 0
        total = float(m.sum())
        u_total = float(m @ u) / total
        coef = (m * du + dm * (u - u_total)) / total
        return u_total, coef @ g, clear_base, clear_board, int(m.size)

    def potential_and_gradient(self, pose_odom: ArrayLike,
                               board_pose_base: ArrayLike | None = None
                               ) -> tuple[float, FloatArray]:
        """U_total [J] and its gradient ∂U/∂(x, y, yaw) of the base pose in ``odom`` [N, N, N·m].

        Args:
            pose_odom: (3,) base pose [m, m, rad].
            board_pose_base: (3,) board frame in ``base_link`` (ignored unless ``include_board``).
        """
        bp = None if board_pose_base is None else _pose3("board_pose_base", board_pose_base)
        u, grad, _, _, _ = self._evaluate(_pose3("pose_odom", pose_odom), bp)
        return u, grad

    # ------------------------------------------------------------------ per control step
    def query(self, pose_odom: ArrayLike, dt_s: float,
              board_pose_base: ArrayLike | None = None) -> FieldResult:
        """The obstacle wrench on the base at this control step.

        Args:
            pose_odom: (3,) current base pose (odometry) [m, m, rad].
            dt_s: time since the previous query [s] (for the filter and the rate limit).
            board_pose_base: (3,) board frame (x, y, yaw) in ``base_link`` from the arm kinematics.

        Returns:
            The filtered wrench (fx, fy, tau_z) in ``base_link`` axes and the diagnostics.
        """
        pose = _pose3("pose_odom", pose_odom)
        bp = None if board_pose_base is None else _pose3("board_pose_base", board_pose_base)
        output, raw, u, grad, clear_base, clear_board, n = self._filtered_step(pose, dt_s, bp)
        return FieldResult(wrench_obs=np.array(output), wrench_raw=np.array(raw),
                           clearance_m=min(clear_base, clear_board), clearance_base_m=clear_base,
                           clearance_board_m=clear_board, potential_j=u, gradient_odom=grad,
                           n_points=n)

    def query_checked(self, pose_odom: FloatArray, dt_s: float,
                      board_pose_base: FloatArray | None) -> tuple[list[float], float]:
        """:meth:`query`'s filtered wrench (fx, fy, tau_z) and clearance for a float64 (3,)
        ``pose_odom`` and ``board_pose_base`` (or None), without the diagnostics
        (the controller's hot path: its odometry is checked, the board pose is kinematics). A
        pose that is not finite goes through :meth:`query`'s checks (and raises there)."""
        total = float(pose_odom[0]) + float(pose_odom[1]) + float(pose_odom[2])
        if board_pose_base is not None:
            total += float(board_pose_base[0]) + float(board_pose_base[1]) + float(board_pose_base[2])
        if not math.isfinite(total):
            f = self.query(pose_odom, dt_s, board_pose_base)
            return f.wrench_obs.tolist(), f.clearance_m
        output, _, _, _, clear_base, clear_board, _ = self._filtered_step(
            pose_odom, dt_s, board_pose_base)
        return list(output), min(clear_base, clear_board)

    def _filtered_step(self, pose: FloatArray, dt_s: float, bp: FloatArray | None
                       ) -> tuple[list[float], list[float], float, FloatArray, float, float, int]:
        """One query on checked inputs: (filtered wrench, raw wrench, U, its gradient, the
        clearances of base and board, the pairs used); the filter state advances."""
        u, grad, clear_base, clear_board, n = self._evaluate(pose, bp)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        g0, g1, g2 = grad.tolist()
        raw = [-(c * g0 + s * g1), -(-s * g0 + c * g1), -g2]
        p = self.params
        filter_output(self._filt, raw[0], raw[1], raw[2], float(dt_s), p.lowpass_cutoff_hz,
                      p.rate_limit_force_nps, p.rate_limit_torque_nmps)
        output = self._filt[3:].tolist()
        return output, raw, u, grad, clear_base, clear_board, n
