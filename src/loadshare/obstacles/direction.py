"""Direction proposal: when the pull runs straight into an obstacle face, slide toward the free side.

The thesis (ch. 8) names the limitation: a potential field cannot propose a direction when the
human's force is parallel to the obstacle gradient; the robot only slows down and the partner must
steer around by hand. This module detects that situation and adds a tangential force:

1. The pull direction u is the planar part of F_ext, low-passed in ``odom`` (time constant
   ``pull_filter_s``) so that a jittery hand does not swing it. Coordinates along u (a) and to its
   left (b) are centred on the base; the robot occupies the box [a_min, a_max] × [b_min, b_max]
   spanned by its footprint (and the board's, when included).
2. Engage when obstacle points lie straight ahead of that box within ``engage_distance_m``, the
   face they form is nearly perpendicular to the pull (line fit; angle below ``face_angle_on_rad``)
   and the base has nearly stopped along the pull (below ``stall_speed_mps``, estimated from the
   poses): the field has done what it can. While the robot still moves, as at the entrance of a
   passage it is being centred into, nothing is proposed.
3. For each side, find the smallest sideways shift t to a free lane: the box shifted by t must
   hold no point within ``lookahead_m`` ahead, with ``gap_margin_m`` to spare on each side — a gap
   wider than the footprint plus margins, or the free end of the blocking obstacle — and the
   sideways slide itself must not run into points beside the robot. Take the nearer side; keep it
   unless the other becomes nearer by ``switch_margin_m`` or it closes (hysteresis).
4. No side within ``max_shift_m``: a dead end. Report ``blocked`` (after ``blocked_confirm_s``) and
   propose nothing, so the field simply holds the robot instead of oscillating.

The tangential force along ±(u rotated by 90°) is ``min(tangential_gain · |F_pull|,
tangential_max_n, shift_gain_npm · shift still to go)``, so it fades as the lane opens; it ramps at
``tangential_rate_nps`` and enters the base row of (6.3) next to F_obs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from loadshare.errors import InputError
from loadshare.io_types import FloatArray
from loadshare.obstacles._direction_kernels import free_lane_shifts_kernel, lane_geometry
from loadshare.params import FieldParams

_FRONT_TOLERANCE_M = 0.02  # points up to this far behind the front still count as ahead (corners)
_FACE_SPAN_M = 0.2  # a face narrower than this (a post) is taken as facing the pull
_FACE_DEPTH_M = 0.3  # points up to this far behind the nearest blocking point form its face
_ENGAGE_HYSTERESIS_M = 0.2  # an engaged proposal tolerates the face this much farther away
_ALIGN_TOLERANCE_RAD = 0.25  # yaw relative to the pull below which the aligned box is planned with


@dataclass(frozen=True)
class DirectionResult:
    """The proposal of one control step.

    Attributes:
        wrench_tangential: (3,) [N, N, N·m] force to add to F_obs, ``base_link`` axes (tau_z = 0).
        side: +1 slide to the left of the pull, −1 to the right, 0 no proposal.
        blocked: True in a dead end (no free side within ``max_shift_m``).
        engaged: True while the pull runs into a face.
        face_angle_rad: angle between the pull and the face normal (nan: nothing ahead).
        obstacle_ahead_m: distance from the robot's front to the nearest point ahead [m] (inf: none).
        shift_left_m, shift_right_m: sideways shift to the nearest free lane on each side [m]
            (inf: none within reach; 0: the lane ahead is free).
    """

    wrench_tangential: FloatArray
    side: int
    blocked: bool
    engaged: bool
    face_angle_rad: float
    obstacle_ahead_m: float
    shift_left_m: float
    shift_right_m: float


def free_lane_shifts(lo: FloatArray, hi: FloatArray, t_min: float, t_max: float, margin: float
                     ) -> tuple[float, float]:
    """The nearest lane positions left (t ≥ 0) and right (t ≤ 0) of the current one.

    The robot's box shifted sideways by t touches a point when t lies in that point's open interval
    (lo_i, hi_i). The shifts in [t_min, t_max] outside every interval form free stretches; a stretch
    at least ``2·margin`` long is a lane, and within it the robot may stand anywhere at least
    ``margin`` from its ends.

    Returns:
        (t_left, t_right): the smallest such shift ≥ 0 and the magnitude of the largest ≤ 0 (inf
        when there is none; both 0 when the robot already stands in a lane).
    """
    # a compiled loop over the intervals sorted by lo
    return free_lane_shifts_kernel(np.ascontiguousarray(lo, dtype=np.float64),
                                   np.ascontiguousarray(hi, dtype=np.float64), float(t_min),
                                   float(t_max), float(margin))


class DirectionProposal:
    """Pick and hold a free side when the human pulls straight into an obstacle (module docstring).

    Args:
        params: the field parameters (direction group).
        footprint_half_extents_m: (hx, hy) of the base rectangle [m].
        board_length_m: length of the carried board [m] (used when ``include_board``).
    """

    def __init__(self, params: FieldParams, footprint_half_extents_m: tuple[float, float] = (0.48, 0.40),
                 board_length_m: float = 0.9144) -> None:
        self.params = params
        hx, hy = footprint_half_extents_m
        self._corners_base = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]], dtype=np.float64)
        self._corners_list: list[list[float]] = self._corners_base.tolist()
        self.board_length_m = float(board_length_m)
        w = 0.5 * self.params.board_width_m
        self._board_local = np.array(
            [[0.0, w], [self.board_length_m, w], [self.board_length_m, -w], [0.0, -w]])
        self.reset()

    def reset(self) -> None:
        """Forget the pull direction, the chosen side and the timers."""
        # the filtered pull direction (odom), the base's last position and the tangential force
        # (odom) as Python floats: per step the proposal is scalar arithmetic on 2-vectors
        self._ux = self._uy = 0.0
        self._side = 0
        self._engaged = False
        self._lost_s = 0.0
        self._idle_s = 0.0
        self._no_side_s = 0.0
        self._blocked = False
        self._tx = self._ty = 0.0
        self._last_xy: tuple[float, float] | None = None
        self._speed_along: float | None = None  # unknown until two poses were seen

    def _outline_base(self, board_pose_base: FloatArray | None) -> list[list[float]]:
        """The base's corners, then the board's when included: (x, y) in ``base_link`` [m]."""
        if not (self.params.include_board and board_pose_base is not None):
            return self._corners_list
        c, s = math.cos(board_pose_base[2]), math.sin(board_pose_base[2])
        # (the product in numpy: BLAS rounds it, with fused multiply-adds, as it always did)
        board = board_pose_base[:2] + self._board_local @ np.array([[c, s], [-s, c]])
        return self._corners_list + board.tolist()

    def update(self, pose_odom: ArrayLike, wrench_ext_base: ArrayLike, points_odom: ArrayLike, dt_s: float,
               board_pose_base: ArrayLike | None = None) -> DirectionResult:
        """One control step of the proposal.

        Args:
            pose_odom: (3,) base pose (x, y, yaw) in ``odom`` [m, m, rad].
            wrench_ext_base: (6,) F_ext in the control frame (``base_link`` axes) [N, N·m].
            points_odom: (N, 2) obstacle points (memory, human masked) [m].
            dt_s: time since the previous update [s].
            board_pose_base: (3,) board frame (x, y, yaw) in ``base_link`` (used when ``include_board``).

        Raises:
            InputError: a non-finite pose or wrench.
        """
        pose = np.asarray(pose_odom, dtype=np.float64)
        wrench = np.asarray(wrench_ext_base, dtype=np.float64).ravel()
        if pose.shape != (3,) or wrench.size < 2:
            raise InputError("pose_odom (3,) and wrench_ext_base (6,): must be finite")
        x, y, yaw = pose.tolist()
        w0, w1 = wrench[:2].tolist()
        # a finite sum has finite terms (one reduction); an infinite one may be an overflow
        if not math.isfinite(x + y + yaw + float(wrench.sum())) and not (
                np.all(np.isfinite(pose)) and np.all(np.isfinite(wrench))):
            raise InputError("pose_odom (3,) and wrench_ext_base (6,): must be finite")
        bp = None if board_pose_base is None else np.asarray(board_pose_base, dtype=np.float64)
        p = self.params
        dt = min(max(float(dt_s), 0.0), 0.1) if math.isfinite(dt_s) else 0.0
        c, s = math.cos(yaw), math.sin(yaw)
        pull = self._track_pull(c * w0 - s * w1, s * w0 + c * w1, dt)
        ux, uy = self._ux, self._uy
        u_norm = float(np.hypot(ux, uy))
        self._track_speed(x, y, u_norm, dt)
        ahead, angle, t_left, t_right = math.inf, math.nan, 0.0, 0.0
        if p.direction_enabled and u_norm > 1e-6 and (pull >= p.min_pull_n or self._engaged):
            ahead, angle, t_left, t_right = self._geometry(
                pose, ux / u_norm, uy / u_norm, points_odom, bp)
        self._update_engagement(pull, ahead, angle, t_left == 0.0 or t_right == 0.0, dt)
        if self._engaged:
            self._choose_side(t_left, t_right, dt)
        else:
            self._no_side_s = 0.0
            self._blocked = False

        target_x = target_y = 0.0
        to_go = t_left if self._side > 0 else t_right
        if self._engaged and self._side != 0 and not self._blocked and math.isfinite(to_go):
            gain = self._side * min(p.tangential_gain * pull, p.tangential_max_n, p.shift_gain_npm * to_go)
            target_x, target_y = gain * (-uy / u_norm), gain * (ux / u_norm)
        dx, dy = target_x - self._tx, target_y - self._ty
        step = p.tangential_rate_nps * dt
        n = float(np.hypot(dx, dy))
        if n > step:
            k = step / n
            dx, dy = dx * k, dy * k
        tx, ty = self._tx + dx, self._ty + dy
        self._tx, self._ty = tx, ty
        return DirectionResult(wrench_tangential=np.array([c * tx + s * ty, -s * tx + c * ty, 0.0]),
                               side=self._side if self._engaged else 0, blocked=self._blocked,
                               engaged=self._engaged, face_angle_rad=angle, obstacle_ahead_m=ahead,
                               shift_left_m=t_left, shift_right_m=t_right)

    def _track_pull(self, fx_odom: float, fy_odom: float, dt: float) -> float:
        """Low-pass the pull direction (odom); return the pull's magnitude [N]."""
        pull = float(np.hypot(fx_odom, fy_odom))
        if pull >= self.params.min_pull_n:
            rx, ry = fx_odom / pull, fy_odom / pull
            if self._ux == 0.0 and self._uy == 0.0:
                self._ux, self._uy = rx, ry
            else:
                k = 1.0 - math.exp(-dt / self.params.pull_filter_s)
                self._ux, self._uy = self._ux + k * (rx - self._ux), self._uy + k * (ry - self._uy)
        return pull

    def _track_speed(self, x: float, y: float, u_norm: float, dt: float) -> None:
        """Low-pass the base speed along the pull, from successive poses."""
        if self._last_xy is not None and dt > 0.0 and u_norm > 1e-6:
            v_along = ((x - self._last_xy[0]) * self._ux + (y - self._last_xy[1]) * self._uy) / (dt * u_norm)
            if self._speed_along is None:
                self._speed_along = v_along
            else:
                a = 1.0 - math.exp(-dt / self.params.pull_filter_s)
                self._speed_along += a * (v_along - self._speed_along)
        self._last_xy = (x, y)

    def _update_engagement(self, pull: float, ahead: float, angle: float, lane_free: bool, dt: float) -> None:
        """Engage on a face met head-on by a stalled pull; release with hysteresis."""
        p = self.params
        facing = pull >= p.min_pull_n and math.isfinite(ahead) and math.isfinite(angle)
        if self._engaged:
            facing = facing and ahead <= p.engage_distance_m + _ENGAGE_HYSTERESIS_M and angle <= p.face_angle_off_rad
        else:
            facing = (facing and ahead <= p.engage_distance_m and angle <= p.face_angle_on_rad
                      and self._speed_along is not None and self._speed_along < p.stall_speed_mps)
        if facing and not lane_free:
            self._engaged = True
            self._lost_s = 0.0
        elif self._engaged:
            self._lost_s += dt
            if lane_free or self._lost_s >= p.hold_s:
                self._engaged = False
                self._idle_s = 0.0
        if not self._engaged:
            # The side is remembered for hold_s, so that a face met again soon is passed the same way.
            self._idle_s += dt
            if self._idle_s >= p.hold_s:
                self._side = 0

    def _choose_side(self, t_left: float, t_right: float, dt: float) -> None:
        p = self.params
        shifts = {1: t_left, -1: t_right}
        feasible = [k for k, t in shifts.items() if math.isfinite(t)]
        if not feasible:
            self._no_side_s += dt
            self._side = 0 if self._no_side_s >= p.blocked_confirm_s else self._side
            self._blocked = self._no_side_s >= p.blocked_confirm_s
            return
        self._no_side_s = 0.0
        self._blocked = False
        best = min(feasible, key=lambda k: (shifts[k], -k))
        if self._side not in feasible or shifts[best] + p.switch_margin_m < shifts[self._side]:
            self._side = best

    def _geometry(self, pose: FloatArray, ux: float, uy: float, points_odom: ArrayLike,
                  board_pose_base: FloatArray | None) -> tuple[float, float, float, float]:
        """Distance ahead, face angle, and the free shifts to the left and right (pull (ux, uy))."""
        p = self.params
        # The robot's box in the pull frame. Within _ALIGN_TOLERANCE_RAD of an axis of the pull the
        # box of the aligned robot is used: the robot straightens as it follows, and a few degrees
        # of yaw must not make a passage look closed (the field handles the fine alignment).
        phi = math.atan2(uy, ux) - float(pose[2])
        snap = phi - (math.pi / 2) * round(phi / (math.pi / 2))
        if abs(snap) < _ALIGN_TOLERANCE_RAD:
            phi -= snap
        cp, sp = math.cos(phi), math.sin(phi)
        outline = self._outline_base(board_pose_base)
        oa = [ox * cp + oy * sp for ox, oy in outline]
        ob = [-ox * sp + oy * cp for ox, oy in outline]
        u = np.array([ux, uy])
        v = np.array([-uy, ux])
        a_min, a_max, b_min, b_max = min(oa), max(oa), min(ob), max(ob)
        pts = np.asarray(points_odom, dtype=np.float64).reshape(-1, 2)
        if not math.isfinite(float(pts.sum())):  # (a finite sum: every point is finite)
            pts = pts[np.all(np.isfinite(pts), axis=1)]
        rel = pts - pose[:2]
        a, b = rel @ u, rel @ v
        # A compiled loop over the points: those ahead within the box's lane block; the face is the
        # blocking points up to _FACE_DEPTH_M behind the nearest; the lane intervals are those of the
        # points ahead within lookahead_m. Points beside the box limit the slide, except those an
        # oblique face (up to the release angle) explains: the field keeps the robot off such a face
        # while it slides along it.
        blocking, ahead, fa, fb, lo, hi, room_left, room_right = lane_geometry(
            a, b, a_min, a_max, b_min, b_max, _FRONT_TOLERANCE_M,
            max(p.lookahead_m, p.engage_distance_m + _ENGAGE_HYSTERESIS_M), _FACE_DEPTH_M,
            p.lookahead_m, math.tan(p.face_angle_off_rad))
        if not blocking:
            return math.inf, math.nan, 0.0, 0.0
        angle = 0.0
        if fb.max() - fb.min() >= _FACE_SPAN_M and fb.size >= 3:
            slope = np.polyfit(fb, fa, 1)[0]
            angle = float(math.atan(abs(slope)))
        t_left, t_right = free_lane_shifts(lo, hi, -min(p.max_shift_m, room_right),
                                           min(p.max_shift_m, room_left), p.gap_margin_m)
        return ahead, angle, t_left, t_right
