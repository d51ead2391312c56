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
from loadshare.obstacles._direction_kernels import (
    G_ALIGN_TOLERANCE,
    G_BLOCK_REACH,
    G_ENABLED,
    G_FACE_DEPTH,
    G_FACE_SPAN,
    G_FRONT_TOLERANCE,
    G_GAP_MARGIN,
    G_INCLUDE_BOARD,
    G_LOOKAHEAD,
    G_MAX_SHIFT,
    G_SLOPE,
    GEOMETRY_SIZE,
    LAW_SIZE,
    P_ANGLE_OFF,
    P_ANGLE_ON,
    P_CONFIRM,
    P_ENGAGE,
    P_GAIN,
    P_HOLD,
    P_HYSTERESIS,
    P_MAX,
    P_MIN_PULL,
    P_PULL_FILTER,
    P_RATE,
    P_SHIFT_GAIN,
    P_STALL,
    P_SWITCH,
    S_BLOCKED,
    S_ENGAGED,
    S_SIDE,
    STATE_SIZE,
    free_lane_shifts_kernel,
    proposal_step_at,
)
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
        self.board_length_m = float(board_length_m)
        w = 0.5 * self.params.board_width_m
        self._board_local = np.array(
            [[0.0, w], [self.board_length_m, w], [self.board_length_m, -w], [0.0, -w]])
        # the reach within which a point ahead blocks, and the release angle's slope
        self._block_reach_m = max(params.lookahead_m, params.engage_distance_m + _ENGAGE_HYSTERESIS_M)
        self._release_slope = math.tan(params.face_angle_off_rad)
        law = np.empty(LAW_SIZE)
        for index, value in ((P_MIN_PULL, params.min_pull_n), (P_PULL_FILTER, params.pull_filter_s),
                             (P_ENGAGE, params.engage_distance_m),
                             (P_HYSTERESIS, _ENGAGE_HYSTERESIS_M),
                             (P_ANGLE_ON, params.face_angle_on_rad),
                             (P_ANGLE_OFF, params.face_angle_off_rad),
                             (P_STALL, params.stall_speed_mps), (P_HOLD, params.hold_s),
                             (P_CONFIRM, params.blocked_confirm_s),
                             (P_SWITCH, params.switch_margin_m), (P_GAIN, params.tangential_gain),
                             (P_MAX, params.tangential_max_n), (P_SHIFT_GAIN, params.shift_gain_npm),
                             (P_RATE, params.tangential_rate_nps)):
            law[index] = value
        self._law = law
        geometry = np.empty(GEOMETRY_SIZE)
        for index, value in ((G_FRONT_TOLERANCE, _FRONT_TOLERANCE_M),
                             (G_BLOCK_REACH, self._block_reach_m), (G_FACE_DEPTH, _FACE_DEPTH_M),
                             (G_LOOKAHEAD, params.lookahead_m), (G_SLOPE, self._release_slope),
                             (G_ALIGN_TOLERANCE, _ALIGN_TOLERANCE_RAD), (G_FACE_SPAN, _FACE_SPAN_M),
                             (G_MAX_SHIFT, params.max_shift_m), (G_GAP_MARGIN, params.gap_margin_m),
                             (G_ENABLED, float(params.direction_enabled)),
                             (G_INCLUDE_BOARD, float(params.include_board))):
            geometry[index] = value
        self._geometry = geometry
        self.reset()

    def reset(self) -> None:
        """Forget the pull direction, the chosen side and the timers."""
        # the filtered pull direction and the tangential force (odom), the side, the engagement,
        # its timers, the last position and the speed along the pull: one array that the
        # compiled per-step logic updates (_direction_kernels.S_*)
        self._state = np.zeros(STATE_SIZE)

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
        fx, fy, ahead, angle, t_left, t_right = self._proposal(
            x, y, yaw, w0, w1, dt_s,
            np.ascontiguousarray(np.asarray(points_odom, dtype=np.float64).reshape(-1, 2)),
            board_pose_base)
        state = self._state
        engaged = bool(state[S_ENGAGED])
        return DirectionResult(wrench_tangential=np.array([fx, fy, 0.0]),
                               side=int(state[S_SIDE]) if engaged else 0,
                               blocked=bool(state[S_BLOCKED]), engaged=engaged,
                               face_angle_rad=angle, obstacle_ahead_m=ahead,
                               shift_left_m=t_left, shift_right_m=t_right)

    def update_checked(self, pose_odom: FloatArray, wrench_ext_base: FloatArray,
                       points_odom: FloatArray, dt_s: float,
                       board_pose_base: FloatArray | None) -> tuple[float, float, bool]:
        """:meth:`update`'s tangential push (fx, fy) and whether the pull is blocked, for a float64
        (3,) pose, a (6,) wrench, C-contiguous float64 (N, 2) points and a board pose (or None),
        without the diagnostics (the controller's hot path). A pose or wrench that is not finite
        goes through :meth:`update`'s checks (and raises there, as it always did)."""
        x, y, yaw = pose_odom.tolist()
        if not math.isfinite(x + y + yaw + float(wrench_ext_base.sum())):
            d = self.update(pose_odom, wrench_ext_base, points_odom, dt_s, board_pose_base)
            return float(d.wrench_tangential[0]), float(d.wrench_tangential[1]), d.blocked
        fx, fy, _, _, _, _ = self._proposal(x, y, yaw, float(wrench_ext_base[0]),
                                            float(wrench_ext_base[1]), dt_s, points_odom,
                                            board_pose_base)
        return fx, fy, bool(self._state[S_BLOCKED])

    def _proposal(self, x: float, y: float, yaw: float, w0: float, w1: float, dt_s: float,
                  pts: FloatArray, board_pose_base: ArrayLike | None
                  ) -> tuple[float, float, float, float, float, float]:
        """One step on checked inputs: (fx, fy, obstacle ahead, face angle, shifts left and
        right); the state advances."""
        has_board = board_pose_base is not None
        bx = by = byaw = 0.0  # (used only where the geometry includes the board: proposal_step_at)
        if has_board:
            bx, by, byaw = (float(v) for v in np.asarray(board_pose_base, dtype=np.float64)[:3])
        # One compiled call (_direction_kernels.proposal_step_at): the pull direction and the speed
        # along it (the module docstring's step 1), the geometry ahead (the box of the base and
        # the board in the pull frame; points ahead within the box's lane block; the face is the
        # blocking points up to _FACE_DEPTH_M behind the nearest; the lane intervals those of the
        # points ahead within lookahead_m; points beside the box limit the slide, except those an
        # oblique face, up to the release angle, explains), then engagement, side and the ramped
        # tangential force (steps 2-4). Within _ALIGN_TOLERANCE_RAD of an axis of the pull the box
        # of the aligned robot is used: the robot straightens as it follows, and a few degrees of
        # yaw must not make a passage look closed (the field handles the fine alignment).
        return proposal_step_at(self._state, self._law, self._geometry, x, y, yaw, w0, w1,
                                float(dt_s), pts, self._corners_base, self._board_local, has_board,
                                bx, by, byaw)
