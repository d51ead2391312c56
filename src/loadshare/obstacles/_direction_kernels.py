"""Compiled (numba) loops of :mod:`loadshare.obstacles.direction`: the same arithmetic, without numpy calls.

Each kernel performs, element by element and in the same order, the operations of the numpy code it
replaced (kept in ``tests/reference/direction_proposal.py``), so the results are equal to the bit,
with one exception: :func:`face_slope`, the closed-form least-squares slope in place of
``np.polyfit`` (80–130 µs a call on the project's VM), equal to it within 1e-12 of the slope and
1e-14 rad of the face angle, which only thresholds read. :func:`proposal_step` is a whole step of
the proposal in one call (issue 16: a compiled call costs 4–7 µs cold, its arithmetic aside).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from loadshare._blas_kernels import dot2_row, points_from_frame
from loadshare.io_types import FloatArray
from loadshare.obstacles._field_kernels import step_period


@numba.njit(cache=True, nogil=True, error_model="numpy")
def free_lane_shifts_kernel(lo: FloatArray, hi: FloatArray, t_min: float, t_max: float,
                            margin: float) -> tuple[float, float]:  # pragma: no cover (compiled)
    """:func:`loadshare.obstacles.direction.free_lane_shifts` (intervals with lo < hi)."""
    order = np.argsort(lo)
    n = lo.size
    t_left = math.inf
    t_right = math.inf
    start = t_min
    for q in range(n + 1):
        a = lo[order[q]] if q < n else math.inf
        b = hi[order[q]] if q < n else math.inf
        end = min(a, t_max)
        if end - start >= 2.0 * margin:
            g0 = start + margin
            g1 = end - margin
            if g0 <= 0.0 <= g1:
                return 0.0, 0.0
            if g0 > 0.0:
                t_left = min(t_left, g0)
            else:
                t_right = min(t_right, -g1)
        start = max(start, b)
        if start >= t_max:
            break
    return t_left, t_right


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pull_frame_coordinates(pts: FloatArray, px: float, py: float, ux: float, uy: float
                           ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """The finite points' coordinates along the pull (ux, uy) and to its left, from (px, py).

    ``rel @ (ux, uy)`` and ``rel @ (−uy, ux)`` with ``rel`` the finite rows of ``pts − (px, py)``,
    rounded as numpy's (N, 2) @ (2,) product rounds them: ``fma(r₀, u₀, r₁ u₁)`` for N ≥ 2 rows,
    the plain sum of the two rounded products for one (``tests/test_direction_kernels.py``).
    """
    n = pts.shape[0]
    kept = 0
    for i in range(n):
        if math.isfinite(pts[i, 0]) and math.isfinite(pts[i, 1]):
            kept += 1
    a = np.empty(kept)
    b = np.empty(kept)
    single = kept == 1
    q = 0
    for i in range(n):
        if not (math.isfinite(pts[i, 0]) and math.isfinite(pts[i, 1])):
            continue
        rx = pts[i, 0] - px
        ry = pts[i, 1] - py
        a[q] = dot2_row(rx, ux, ry, uy, single)
        b[q] = dot2_row(rx, -uy, ry, ux, single)
        q += 1
    return a, b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def lane_geometry(a: FloatArray, b: FloatArray, a_min: float, a_max: float, b_min: float,
                  b_max: float, front_tolerance: float, block_reach: float, face_depth: float,
                  lookahead: float, slope: float
                  ) -> tuple[bool, float, FloatArray, FloatArray, FloatArray, FloatArray, float,
                             float]:  # pragma: no cover (compiled)
    """The blocking points, the face, the lane intervals and the room beside the box.

    Returns:
        (any point blocks, distance ahead, face a (F,), face b (F,), lane lo (L,), lane hi (L,),
        room left, room right); with nothing blocking, the rest is empty.
    """
    n = a.size
    gap_min = math.inf
    n_block = 0
    for i in range(n):
        front = a[i] > a_max - front_tolerance
        if front and b[i] > b_min and b[i] < b_max and a[i] <= a_max + block_reach:
            gap = a[i] - a_max
            if n_block == 0 or gap < gap_min or math.isnan(gap):
                gap_min = gap
            n_block += 1
    empty = np.empty(0)
    if n_block == 0:
        return False, math.inf, empty, empty, empty, empty, math.inf, math.inf
    ahead = max(gap_min, 0.0)
    n_face = 0
    for i in range(n):
        front = a[i] > a_max - front_tolerance
        blocks = front and b[i] > b_min and b[i] < b_max and a[i] <= a_max + block_reach
        if blocks and a[i] - a_max <= gap_min + face_depth:
            n_face += 1
    fa = np.empty(n_face)
    fb = np.empty(n_face)
    n_lane = 0
    room_left = math.inf
    room_right = math.inf
    q = 0
    for i in range(n):
        front = a[i] > a_max - front_tolerance
        blocks = front and b[i] > b_min and b[i] < b_max and a[i] <= a_max + block_reach
        if blocks and a[i] - a_max <= gap_min + face_depth:
            fa[q] = a[i]
            fb[q] = b[i]
            q += 1
        if front and a[i] <= a_max + lookahead:
            n_lane += 1
        # Points beside the box limit the slide, except those an oblique face explains.
        if a[i] >= a_min - front_tolerance:
            if b[i] >= b_max and a[i] < a_max - slope * (b[i] - b_max):
                room_left = min(room_left, b[i] - b_max)
            if b[i] <= b_min and a[i] < a_max - slope * (b_min - b[i]):
                room_right = min(room_right, b_min - b[i])
    lo = np.empty(n_lane)
    hi = np.empty(n_lane)
    q = 0
    for i in range(n):
        if a[i] > a_max - front_tolerance and a[i] <= a_max + lookahead:
            lo[q] = b[i] - b_max
            hi[q] = b[i] - b_min
            q += 1
    return True, ahead, fa, fb, lo, hi, room_left, room_right


# The proposal's state between steps (DirectionProposal._state), one float64 array: the filtered
# pull direction (odom), the side, the engagement and its timers, the tangential force (odom), the
# last position and the speed along the pull (each with a flag: unknown until seen).
S_UX, S_UY, S_SIDE, S_ENGAGED, S_LOST, S_IDLE, S_NO_SIDE, S_BLOCKED = 0, 1, 2, 3, 4, 5, 6, 7
S_TX, S_TY, S_HAS_LAST, S_LAST_X, S_LAST_Y, S_HAS_SPEED, S_SPEED = 8, 9, 10, 11, 12, 13, 14
STATE_SIZE = 15

# The parameters the per-step logic reads (DirectionProposal._law), one float64 array.
P_MIN_PULL, P_PULL_FILTER, P_ENGAGE, P_HYSTERESIS, P_ANGLE_ON, P_ANGLE_OFF, P_STALL = 0, 1, 2, 3, 4, 5, 6
P_HOLD, P_CONFIRM, P_SWITCH, P_GAIN, P_MAX, P_SHIFT_GAIN, P_RATE = 7, 8, 9, 10, 11, 12, 13
LAW_SIZE = 14


@numba.njit(cache=True, nogil=True, error_model="numpy")
def track_pull_and_speed(state: FloatArray, law: FloatArray, x: float, y: float, fx_odom: float,
                         fy_odom: float, dt: float) -> tuple[float, float]:  # pragma: no cover
    """``_track_pull`` then ``_track_speed`` of the proposal: (pull [N], |u|), ``state`` updated."""
    pull = np.hypot(fx_odom, fy_odom)
    if pull >= law[P_MIN_PULL]:
        rx = fx_odom / pull
        ry = fy_odom / pull
        if state[S_UX] == 0.0 and state[S_UY] == 0.0:
            state[S_UX] = rx
            state[S_UY] = ry
        else:
            k = 1.0 - math.exp(-dt / law[P_PULL_FILTER])
            state[S_UX] = state[S_UX] + k * (rx - state[S_UX])
            state[S_UY] = state[S_UY] + k * (ry - state[S_UY])
    ux = state[S_UX]
    uy = state[S_UY]
    u_norm = np.hypot(ux, uy)
    if state[S_HAS_LAST] != 0.0 and dt > 0.0 and u_norm > 1e-6:
        v_along = ((x - state[S_LAST_X]) * ux + (y - state[S_LAST_Y]) * uy) / (dt * u_norm)
        if state[S_HAS_SPEED] == 0.0:
            state[S_SPEED] = v_along
            state[S_HAS_SPEED] = 1.0
        else:
            a = 1.0 - math.exp(-dt / law[P_PULL_FILTER])
            state[S_SPEED] += a * (v_along - state[S_SPEED])
    state[S_HAS_LAST] = 1.0
    state[S_LAST_X] = x
    state[S_LAST_Y] = y
    return pull, u_norm


@numba.njit(cache=True, nogil=True, error_model="numpy")
def engage_and_slide(state: FloatArray, law: FloatArray, pull: float, u_norm: float, ahead: float,
                     angle: float, t_left: float, t_right: float, dt: float
                     ) -> tuple[float, float]:  # pragma: no cover (compiled)
    """``_update_engagement``, ``_choose_side`` and the ramped tangential force of the proposal:
    the force (tx, ty) in ``odom`` [N], ``state`` updated."""
    # _update_engagement
    lane_free = t_left == 0.0 or t_right == 0.0
    engaged = state[S_ENGAGED] != 0.0
    facing = pull >= law[P_MIN_PULL] and math.isfinite(ahead) and math.isfinite(angle)
    if engaged:
        facing = facing and ahead <= law[P_ENGAGE] + law[P_HYSTERESIS] and angle <= law[P_ANGLE_OFF]
    else:
        facing = (facing and ahead <= law[P_ENGAGE] and angle <= law[P_ANGLE_ON]
                  and state[S_HAS_SPEED] != 0.0 and state[S_SPEED] < law[P_STALL])
    if facing and not lane_free:
        engaged = True
        state[S_LOST] = 0.0
    elif engaged:
        state[S_LOST] += dt
        if lane_free or state[S_LOST] >= law[P_HOLD]:
            engaged = False
            state[S_IDLE] = 0.0
    if not engaged:
        state[S_IDLE] += dt
        if state[S_IDLE] >= law[P_HOLD]:
            state[S_SIDE] = 0.0
    state[S_ENGAGED] = 1.0 if engaged else 0.0
    # _choose_side (left, +1, first; a tie goes to the left)
    if engaged:
        left_ok = math.isfinite(t_left)
        right_ok = math.isfinite(t_right)
        if not (left_ok or right_ok):
            state[S_NO_SIDE] += dt
            confirmed = state[S_NO_SIDE] >= law[P_CONFIRM]
            if confirmed:
                state[S_SIDE] = 0.0
            state[S_BLOCKED] = 1.0 if confirmed else 0.0
        else:
            state[S_NO_SIDE] = 0.0
            state[S_BLOCKED] = 0.0
            best = 1.0 if left_ok and (not right_ok or t_left <= t_right) else -1.0
            t_best = t_left if best > 0.0 else t_right
            side = state[S_SIDE]
            side_ok = (side == 1.0 and left_ok) or (side == -1.0 and right_ok)
            if not side_ok or t_best + law[P_SWITCH] < (t_left if side == 1.0 else t_right):
                state[S_SIDE] = best
    else:
        state[S_NO_SIDE] = 0.0
        state[S_BLOCKED] = 0.0
    # the tangential force, ramped
    side = state[S_SIDE]
    target_x = 0.0
    target_y = 0.0
    to_go = t_left if side > 0.0 else t_right
    if engaged and side != 0.0 and state[S_BLOCKED] == 0.0 and math.isfinite(to_go):
        gain = side * min(law[P_GAIN] * pull, law[P_MAX], law[P_SHIFT_GAIN] * to_go)
        target_x = gain * (-state[S_UY] / u_norm)
        target_y = gain * (state[S_UX] / u_norm)
    dx = target_x - state[S_TX]
    dy = target_y - state[S_TY]
    step = law[P_RATE] * dt
    n = np.hypot(dx, dy)
    if n > step:
        k = step / n
        dx = dx * k
        dy = dy * k
    state[S_TX] = state[S_TX] + dx
    state[S_TY] = state[S_TY] + dy
    return state[S_TX], state[S_TY]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def face_slope(x: FloatArray, y: FloatArray) -> float:  # pragma: no cover (compiled)
    """The slope of the least-squares line y = slope·x + c through (x, y) (n ≥ 2, x not all
    equal): Σ(x − x̄)(y − ȳ) / Σ(x − x̄)², the means first (two passes)."""
    n = x.size
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += x[i]
        my += y[i]
    mx /= n
    my /= n
    sxy = 0.0
    sxx = 0.0
    for i in range(n):
        dx = x[i] - mx
        sxy += dx * (y[i] - my)
        sxx += dx * dx
    return sxy / sxx


@numba.njit(cache=True, nogil=True, error_model="numpy")
def proposal_step(state: FloatArray, law: FloatArray, x: float, y: float, yaw: float, w0: float,
                  w1: float, dt: float, geometry_on: bool, pts: FloatArray, corners: FloatArray,
                  board_local: FloatArray, with_board: bool, bx: float, by: float, byaw: float,
                  front_tolerance: float, block_reach: float, face_depth: float, lookahead: float,
                  slope: float, align_tolerance: float, face_span: float, max_shift: float,
                  gap_margin: float
                  ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """One step of :meth:`loadshare.obstacles.direction.DirectionProposal.update` after its input
    checks, in one call: the pull and the speed along it (:func:`track_pull_and_speed`), the
    geometry (the box of the base's ``corners`` and, ``with_board``, the board's outline at
    (bx, by, byaw) in the pull frame; :func:`pull_frame_coordinates`, :func:`lane_geometry`,
    :func:`free_lane_shifts_kernel`), then :func:`engage_and_slide`. The glue between them is the
    plain-float arithmetic of the Python code it replaced, in its order, so the results are the
    same to the bit (``tests/test_direction_kernels.py``).

    A face at least ``face_span`` wide with 3 points or more gets its angle from the
    least-squares line a(b) through its points (:func:`face_slope`, the numpy code's
    ``np.polyfit(fb, fa, 1)`` to within 1e-12 of the slope, 1e-14 rad of the angle: its only
    difference from that code).

    Returns:
        (fx, fy) of the tangential force in ``base_link``, distance ahead [m], face angle [rad],
        shift left and right [m].
    """
    c = math.cos(yaw)
    s = math.sin(yaw)
    pull, u_norm = track_pull_and_speed(state, law, x, y, c * w0 - s * w1, s * w0 + c * w1, dt)
    ahead = math.inf
    angle = math.nan
    t_left = 0.0
    t_right = 0.0
    if geometry_on and u_norm > 1e-6 and (pull >= law[P_MIN_PULL] or state[S_ENGAGED] != 0.0):
        ux = state[S_UX] / u_norm
        uy = state[S_UY] / u_norm
        # the robot's box in the pull frame, snapped to the aligned robot near an axis of the pull
        phi = math.atan2(uy, ux) - yaw
        snap = phi - (math.pi / 2) * np.rint(phi / (math.pi / 2))  # round(): half to even
        if abs(snap) < align_tolerance:
            phi -= snap
        cp = math.cos(phi)
        sp = math.sin(phi)
        board = board_local  # the board's outline in base_link, read only with_board
        if with_board:
            cb = math.cos(byaw)
            sb = math.sin(byaw)
            board = np.empty_like(board_local)
            points_from_frame(board_local, bx, by, cb, sb, -sb, cb, board)
        n_corners = corners.shape[0]
        a_min = a_max = b_min = b_max = 0.0
        for i in range(n_corners + (board.shape[0] if with_board else 0)):
            ox, oy = ((corners[i, 0], corners[i, 1]) if i < n_corners
                      else (board[i - n_corners, 0], board[i - n_corners, 1]))
            oa = ox * cp + oy * sp
            ob = -ox * sp + oy * cp
            if i == 0:
                a_min = a_max = oa
                b_min = b_max = ob
                continue
            # min and max as Python's builtins take them from a list: the first, replaced by a
            # strictly smaller or larger one
            if oa < a_min:
                a_min = oa
            if oa > a_max:
                a_max = oa
            if ob < b_min:
                b_min = ob
            if ob > b_max:
                b_max = ob
        a, b = pull_frame_coordinates(pts, x, y, ux, uy)
        blocking, ahead_g, fa, fb, lo, hi, room_left, room_right = lane_geometry(
            a, b, a_min, a_max, b_min, b_max, front_tolerance, block_reach, face_depth, lookahead,
            slope)
        if blocking:
            ahead = ahead_g
            angle = 0.0
            # min(max_shift, room) as Python's builtin takes it
            right = room_right if room_right < max_shift else max_shift
            left = room_left if room_left < max_shift else max_shift
            if fb.max() - fb.min() >= face_span and fb.size >= 3:
                angle = math.atan(abs(face_slope(fb, fa)))
            t_left, t_right = free_lane_shifts_kernel(lo, hi, -right, left, gap_margin)
    tx, ty = engage_and_slide(state, law, pull, u_norm, ahead, angle, t_left, t_right, dt)
    return c * tx + s * ty, -s * tx + c * ty, ahead, angle, t_left, t_right


# The geometry the per-step logic reads (DirectionProposal._geometry), one float64 array.
G_FRONT_TOLERANCE, G_BLOCK_REACH, G_FACE_DEPTH, G_LOOKAHEAD, G_SLOPE, G_ALIGN_TOLERANCE = range(6)
G_FACE_SPAN, G_MAX_SHIFT, G_GAP_MARGIN, G_ENABLED, G_INCLUDE_BOARD = range(6, 11)
GEOMETRY_SIZE = 11


@numba.njit(cache=True, nogil=True, error_model="numpy")
def proposal_step_at(state: FloatArray, law: FloatArray, geometry: FloatArray, x: float, y: float,
                     yaw: float, w0: float, w1: float, dt_s: float, pts: FloatArray,
                     corners: FloatArray, board_local: FloatArray, has_board: bool, bx: float,
                     by: float, byaw: float
                     ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """:func:`proposal_step` as ``DirectionProposal._proposal`` calls it: the period of
    :func:`~loadshare.obstacles._field_kernels.step_period`, the board used when the geometry
    includes it and ``has_board`` (else its pose is zero), the constants read from ``geometry``
    (``G_*``)."""
    dt = step_period(dt_s)
    with_board = geometry[G_INCLUDE_BOARD] != 0.0 and has_board
    if not with_board:
        bx = by = byaw = 0.0
    return proposal_step(
        state, law, x, y, yaw, w0, w1, dt, geometry[G_ENABLED] != 0.0, pts, corners, board_local,
        with_board, bx, by, byaw, geometry[G_FRONT_TOLERANCE], geometry[G_BLOCK_REACH],
        geometry[G_FACE_DEPTH], geometry[G_LOOKAHEAD], geometry[G_SLOPE],
        geometry[G_ALIGN_TOLERANCE], geometry[G_FACE_SPAN], geometry[G_MAX_SHIFT],
        geometry[G_GAP_MARGIN])
