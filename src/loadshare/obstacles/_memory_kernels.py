"""Compiled (numba) loops of :mod:`loadshare.obstacles.memory`: the same arithmetic, without numpy calls.

Each kernel performs, element by element and in the same order, the operations of the numpy code it
replaced (kept in ``tests/reference/obstacle_memory.py``), so the results are equal to the bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare._blas_kernels import pairwise_sum, points_from_frame
from loadshare._exact_math_kernels import hypot as exact_hypot
from loadshare.io_types import FloatArray
from loadshare.obstacles._human_mask_kernels import farther_than


@numba.njit(cache=True, nogil=True, error_model="numpy")
def sweep_candidates(sweep_local: FloatArray, n_steps: int, depth: float, ux: float, uy: float,
                     hx: float, hy: float) -> FloatArray:  # pragma: no cover (compiled)
    """Outline points shifted by every step along the unit direction (ux, uy), outside the footprint."""
    n_pts = sweep_local.shape[0]
    out = np.empty((n_steps * n_pts, 2))
    step = depth / n_steps
    q = 0
    for k in range(n_steps):
        t = float(k + 1) * step
        sx = t * ux
        sy = t * uy
        for j in range(n_pts):
            cx = sweep_local[j, 0] + sx
            cy = sweep_local[j, 1] + sy
            if abs(cx) > hx or abs(cy) > hy:
                out[q, 0] = cx
                out[q, 1] = cy
                q += 1
    return out[:q]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def swept_counts(sweep_local: FloatArray, n_steps: int, depth: float, ux: float, uy: float,
                 hx: float, hy: float, px: float, py: float, c: float, s: float, known_res: float,
                 known_origin: NDArray[np.int64], t_seen: FloatArray, occ_res: float,
                 occ_origin: NDArray[np.int64], occ: NDArray[np.bool_], t_s: float,
                 free_memory_s: float) -> tuple[int, int, int]:  # pragma: no cover (compiled)
    """(points swept, known, never seen) of the planar sweep in one call: the candidates of
    :func:`sweep_candidates`, put in ``odom`` at the pose (px, py, yaw) as ``p + cand @ [[c, s],
    [−s, c]]`` rounds in numpy (:func:`~loadshare._blas_kernels.points_from_frame`),
    then :func:`unknown_counts`."""
    cand = sweep_candidates(sweep_local, n_steps, depth, ux, uy, hx, hy)
    n = cand.shape[0]
    if n == 0:
        return 0, 0, 0
    xy = np.empty_like(cand)
    points_from_frame(cand, px, py, c, s, -s, c, xy)
    known, never = unknown_counts(xy, known_res, known_origin, t_seen, occ_res, occ_origin, occ,
                                  t_s, free_memory_s)
    return n, known, never


@numba.njit(cache=True, nogil=True, error_model="numpy")
def unknown_counts(xy: FloatArray, known_res: float, known_origin: NDArray[np.int64],
                   t_seen: FloatArray, occ_res: float, occ_origin: NDArray[np.int64],
                   occ: NDArray[np.bool_], t_s: float, free_memory_s: float
                   ) -> tuple[int, int]:  # pragma: no cover (compiled)
    """(points known, points never seen) of ``ObstacleMemory.is_known`` / ``is_never_seen``."""
    nk = t_seen.shape[0]
    no = occ.shape[0]
    known = 0
    never = 0
    for i in range(xy.shape[0]):
        ki = np.int64(math.floor(xy[i, 0] / known_res)) - known_origin[0]
        kj = np.int64(math.floor(xy[i, 1] / known_res)) - known_origin[1]
        oi = np.int64(math.floor(xy[i, 0] / occ_res)) - occ_origin[0]
        oj = np.int64(math.floor(xy[i, 1] / occ_res)) - occ_origin[1]
        in_known = ki >= 0 and ki < nk and kj >= 0 and kj < nk
        is_occ = oi >= 0 and oi < no and oj >= 0 and oj < no and occ[oi, oj]
        is_known = in_known and (t_s - t_seen[ki, kj]) <= free_memory_s
        is_never = (not in_known or t_seen[ki, kj] == -np.inf) and not is_occ
        known += 1 if (is_known or is_occ) else 0
        never += 1 if is_never else 0
    return known, never


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _insert_sorted(win: FloatArray, count: int, v: float) -> None:  # pragma: no cover (compiled)
    """Insert ``v`` into the sorted ``win[:count]``, after the values equal to it."""
    q = count
    while q > 0 and win[q - 1] > v:
        win[q] = win[q - 1]
        q -= 1
    win[q] = v


@numba.njit(cache=True, nogil=True, error_model="numpy")
def smooth_ranges_kernel(r: FloatArray, valid: NDArray[np.bool_], half_window: int,
                         edge_m: float) -> FloatArray:  # pragma: no cover (compiled)
    """:func:`loadshare.obstacles.memory.smooth_ranges` for ``half_window`` ≥ 1 (windows ≤ 128).

    The window's valid finite ranges are kept sorted as the window slides (session 14: the beam
    leaving is removed, the one entering inserted, instead of sorting every window anew). Equal
    values stay in the order of their beams, as the insertion sort of each window had them, so the
    leaving beam is the first of its equals and the sorted window is the same array; its median and
    the mean of the ranges within ``edge_m`` of it are then computed as before (the row summed as
    numpy sums a row: the window, zeros for the others).
    """
    n = r.size
    w = 2 * half_window + 1
    out = r.copy()
    win = np.empty(w)
    row = np.empty(w)
    count = 0
    for j in range(min(half_window + 1, n)):  # beam 0's window: beams 0 … half_window
        if valid[j] and math.isfinite(r[j]):
            _insert_sorted(win, count, r[j])
            count += 1
    for i in range(n):
        if i > 0:
            j_out = i - half_window - 1
            if j_out >= 0 and valid[j_out] and math.isfinite(r[j_out]):
                v = r[j_out]
                q = 0
                while win[q] < v:  # the first of the values equal to v is beam j_out's
                    q += 1
                for t in range(q, count - 1):
                    win[t] = win[t + 1]
                count -= 1
            j_in = i + half_window
            if j_in < n and valid[j_in] and math.isfinite(r[j_in]):
                _insert_sorted(win, count, r[j_in])
                count += 1
        if not valid[i]:
            continue
        median = win[max(count - 1, 0) // 2]
        n_ok = 0
        for q in range(w):
            if q < count and abs(win[q] - median) <= edge_m:
                row[q] = win[q]
                n_ok += 1
            else:
                row[q] = 0.0
        if n_ok > 0:
            out[i] = pairwise_sum(row, w) / n_ok
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def valid_and_smoothed(r: FloatArray, range_min: float, range_max: float, half_window: int,
                       edge_m: float) -> tuple[NDArray[np.bool_], FloatArray]:  # pragma: no cover
    """Which beams are measurements (finite, within [range_min, range_max)) and the ranges
    smoothed across them (:func:`smooth_ranges_kernel`; a copy with ``half_window`` ≤ 0)."""
    n = r.size
    valid = np.empty(n, dtype=np.bool_)
    for i in range(n):
        valid[i] = math.isfinite(r[i]) and r[i] >= range_min and r[i] < range_max
    rs = smooth_ranges_kernel(r, valid, half_window, edge_m) if half_window > 0 else r.copy()
    return valid, rs


@numba.njit(cache=True, nogil=True, error_model="numpy")
def mark_seen(t_seen: FloatArray, disc: NDArray[np.int64], base_i: int, base_j: int,
              origin: NDArray[np.int64], res: float, lx: float, ly: float, lyaw: float,
              vis: FloatArray, angle_min: float, angle_inc: float, known_range: float,
              now: float) -> None:  # pragma: no cover (compiled)
    """``ObstacleMemory._mark_seen``: stamp the known-grid cells of the disc the beams see."""
    nk = t_seen.shape[0]
    n_beams = vis.size
    two_pi = 2.0 * math.pi
    for q in range(disc.shape[0]):
        i = base_i + disc[q, 0]
        j = base_j + disc[q, 1]
        if not (i >= 0 and i < nk and j >= 0 and j < nk):
            continue
        cx = float(i + origin[0]) + 0.5
        cy = float(j + origin[1]) + 0.5
        rx = cx * res - lx
        ry = cy * res - ly
        rho = math.hypot(rx, ry)
        bearing = (math.atan2(ry, rx) - lyaw + math.pi) % two_pi - math.pi
        k = np.int64(np.rint((bearing - angle_min) / angle_inc))
        if not (k >= 0 and k < n_beams):
            continue
        if rho <= min(vis[k] + 0.5 * res, known_range):
            t_seen[i, j] = now


@numba.njit(cache=True, nogil=True, error_model="numpy")
def clear_seen_through(count: NDArray[np.int64], pt: FloatArray, evidence: FloatArray,
                       occ: NDArray[np.bool_], lx: float, ly: float, lyaw: float, vis: FloatArray,
                       angle_min: float, angle_inc: float, clear_margin: float, max_stretch: float,
                       log_odds_miss: float, log_odds_min: float,
                       occupied: float) -> None:  # pragma: no cover (compiled)
    """``ObstacleMemory._clear_seen_through``: evidence against the cells the beams pass beyond."""
    n = vis.size
    two_pi = 2.0 * math.pi
    flat_count = count.reshape(-1)
    flat_pt = pt.reshape(-1, 2)
    flat_ev = evidence.reshape(-1)
    flat_occ = occ.reshape(-1)
    inc = abs(angle_inc)
    for c in range(flat_count.size):
        if flat_count[c] == 0:
            continue
        rx = flat_pt[c, 0] - lx
        ry = flat_pt[c, 1] - ly
        rho = math.hypot(rx, ry)
        bearing = (math.atan2(ry, rx) - lyaw + math.pi) % two_pi - math.pi
        k = int(np.rint((bearing - angle_min) / angle_inc))
        if not (k >= 0 and k < n):
            continue
        before = vis[max(k - 1, 0)]
        after = vis[min(k + 1, n - 1)]
        reach = min(min(before, vis[k]), after)
        # a beam meeting a surface at a grazing angle α ends δ / sin α beyond a point δ in front of it
        cot = abs(after - before) / (2.0 * max(vis[k], 1e-3) * inc)
        stretch = min(math.sqrt(1.0 + cot * cot), max_stretch) if math.isfinite(cot) else 1.0
        if reach > rho + clear_margin * stretch:
            flat_ev[c] = max(flat_ev[c] + log_odds_miss, log_odds_min)
            flat_occ[c] = flat_ev[c] > occupied


@numba.njit(cache=True, nogil=True, error_model="numpy")
def mark_hits(pts: FloatArray, keep: NDArray[np.bool_], res: float, origin: NDArray[np.int64],
              count: NDArray[np.int64], pt: FloatArray, evidence: FloatArray,
              occ: NDArray[np.bool_], t_hit: FloatArray, now: float, count_cap: int,
              log_odds_hit: float, log_odds_max: float,
              occupied: float) -> int:  # pragma: no cover (compiled)
    """``ObstacleMemory._mark_hits`` of the kept points: per cell the mean of its hits, folded in."""
    n = count.shape[0]
    m = pts.shape[0]
    cell = np.empty(m, dtype=np.int64)
    src = np.empty(m, dtype=np.intp)
    k = 0
    for i in range(m):
        if not keep[i]:
            continue
        ci = np.int64(math.floor(pts[i, 0] / res)) - origin[0]
        cj = np.int64(math.floor(pts[i, 1] / res)) - origin[1]
        if ci >= 0 and ci < n and cj >= 0 and cj < n:
            cell[k] = ci * n + cj
            src[k] = i
            k += 1
    if k == 0:
        return 0
    cell = cell[:k]
    order = np.argsort(cell, kind="mergesort")  # stable: each cell's hits summed in input order
    flat_count = count.reshape(-1)
    flat_pt = pt.reshape(-1, 2)
    flat_ev = evidence.reshape(-1)
    flat_occ = occ.reshape(-1)
    flat_t = t_hit.reshape(-1)
    q = 0
    while q < k:
        c = cell[order[q]]
        sx = 0.0
        sy = 0.0
        hits = 0
        while q < k and cell[order[q]] == c:
            sx += pts[src[order[q]], 0]
            sy += pts[src[order[q]], 1]
            hits += 1
            q += 1
        mx = sx / hits
        my = sy / hits
        cnt = min(flat_count[c] + 1, count_cap)
        flat_pt[c, 0] += (mx - flat_pt[c, 0]) / cnt  # running mean, then a moving average
        flat_pt[c, 1] += (my - flat_pt[c, 1]) / cnt
        flat_count[c] = cnt
        flat_ev[c] = min(flat_ev[c] + log_odds_hit, log_odds_max)
        flat_occ[c] = flat_ev[c] > occupied
        flat_t[c] = now
    return k


@numba.njit(cache=True, nogil=True, error_model="numpy")
def scan_visibility_and_hits(r: FloatArray, range_min: float, range_max: float, half_window: int,
                             edge_m: float, angles: FloatArray, lx: float, ly: float, lyaw: float,
                             mark_range: float
                             ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """``ObstacleMemory.insert_scan``'s beams: what each one sees and the hits it marks.

    A beam is a measurement when finite within [range_min, range_max); its range is smoothed
    (:func:`smooth_ranges_kernel`, a copy with ``half_window`` ≤ 0). Returns the visibility of each
    beam (the smoothed range; +Inf for no return, −Inf for NaN, −Inf and out-of-range values) and
    the hits within ``mark_range`` in ``odom`` (K, 2), from the LIDAR's pose (lx, ly, lyaw).
    """
    n = r.size
    valid, rs = valid_and_smoothed(r, range_min, range_max, half_window, edge_m)
    vis = np.empty(n)
    n_hit = 0
    for i in range(n):
        if valid[i]:
            vis[i] = rs[i]
            if rs[i] <= mark_range:
                n_hit += 1
        else:
            vis[i] = math.inf if r[i] == math.inf else -math.inf
    pts = np.empty((n_hit, 2))
    q = 0
    for i in range(n):
        if valid[i] and rs[i] <= mark_range:
            a = lyaw + angles[i]
            pts[q, 0] = lx + rs[i] * math.cos(a)
            pts[q, 1] = ly + rs[i] * math.sin(a)
            q += 1
    return vis, pts


# the memory's constants in insert_scan_kernel (ObstacleMemory._insert_consts, in this order)
K_MARK_RANGE = 0  # mark_range_m
K_CLEAR_MARGIN = 1  # clear_margin_m
K_MAX_STRETCH = 2  # the grazing-angle stretch's cap
K_LOG_ODDS_MISS = 3
K_LOG_ODDS_MIN = 4
K_OCCUPIED = 5  # the log odds above which a cell is occupied
K_LOG_ODDS_HIT = 6
K_LOG_ODDS_MAX = 7
K_KNOWN_RANGE = 8  # known_range_m
K_HUMAN_RADIUS = 9  # human_mask_radius_m
N_INSERT_CONSTS = 10


@numba.njit(cache=True, nogil=True, error_model="numpy")
def insert_scan_kernel(r: FloatArray, range_min: float, range_max: float, half_window: int,
                       edge_m: float, angles: FloatArray, angle_min: float, angle_inc: float,
                       lx: float, ly: float, lyaw: float, now: float, consts: FloatArray,
                       count: NDArray[np.int64], pt: FloatArray, evidence: FloatArray,
                       occ: NDArray[np.bool_], t_hit: FloatArray, occ_res: float,
                       occ_origin: NDArray[np.int64], count_cap: int, t_seen: FloatArray,
                       disc: NDArray[np.int64], base_i: int, base_j: int,
                       known_origin: NDArray[np.int64], known_res: float, has_human: bool,
                       hx: float, hy: float) -> int:  # pragma: no cover (compiled)
    """``ObstacleMemory.insert_scan``'s compiled steps in one call, in their order: what the beams
    see and hit (:func:`scan_visibility_and_hits`), the misses (:func:`clear_seen_through`), the
    seen cells (:func:`mark_seen`), the hits away from the partner (``human_keep_mask``: all kept
    without ``has_human``) folded in (:func:`mark_hits`). Returns the hits marked."""
    vis, pts = scan_visibility_and_hits(r, range_min, range_max, half_window, edge_m, angles, lx,
                                        ly, lyaw, consts[K_MARK_RANGE])
    clear_seen_through(count, pt, evidence, occ, lx, ly, lyaw, vis, angle_min, angle_inc,
                       consts[K_CLEAR_MARGIN], consts[K_MAX_STRETCH], consts[K_LOG_ODDS_MISS],
                       consts[K_LOG_ODDS_MIN], consts[K_OCCUPIED])
    mark_seen(t_seen, disc, base_i, base_j, known_origin, known_res, lx, ly, lyaw, vis, angle_min,
              angle_inc, consts[K_KNOWN_RANGE], now)
    keep = (farther_than(pts, hx, hy, consts[K_HUMAN_RADIUS]) if has_human
            else np.ones(pts.shape[0], dtype=np.bool_))
    return mark_hits(pts, keep, occ_res, occ_origin, count, pt, evidence, occ, t_hit, now,
                     count_cap, consts[K_LOG_ODDS_HIT], consts[K_LOG_ODDS_MAX], consts[K_OCCUPIED])


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _confidence(t_s: float, t_hit: float, decay_s: float) -> float:  # pragma: no cover (compiled)
    """A remembered cell's confidence at ``t_s``: exp(−age / decay), the age counted from its last hit."""
    return math.exp(-max(t_s - t_hit, 0.0) / decay_s)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _forget_cell(flat_occ: NDArray[np.bool_], flat_ev: FloatArray, flat_count: NDArray[np.int64],
                 c: int) -> None:  # pragma: no cover (compiled)
    """Forget cell ``c``: not occupied, no evidence, no hits."""
    flat_occ[c] = False
    flat_ev[c] = 0.0
    flat_count[c] = 0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def forget_decayed(occ: NDArray[np.bool_], evidence: FloatArray, count: NDArray[np.int64],
                   t_hit: FloatArray, t_s: float, decay_s: float,
                   min_confidence: float) -> None:  # pragma: no cover (compiled)
    """What :func:`remembered_points` does to the memory, without gathering the points: a cell
    whose confidence fell below ``min_confidence`` is forgotten (not occupied, no evidence, no hits)."""
    flat_occ = occ.reshape(-1)
    flat_ev = evidence.reshape(-1)
    flat_count = count.reshape(-1)
    flat_t = t_hit.reshape(-1)
    for c in range(flat_occ.size):
        if flat_occ[c] and _confidence(t_s, flat_t[c], decay_s) < min_confidence:
            _forget_cell(flat_occ, flat_ev, flat_count, c)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def remembered_points(occ: NDArray[np.bool_], evidence: FloatArray, count: NDArray[np.int64],
                      pt: FloatArray, t_hit: FloatArray, t_s: float, decay_s: float,
                      min_confidence: float
                      ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover (compiled)
    """``ObstacleMemory.points``: the occupied cells' points and confidences, in cell order; a cell
    whose confidence fell below ``min_confidence`` is forgotten (not occupied, no evidence, no hits)."""
    flat_occ = occ.reshape(-1)
    flat_ev = evidence.reshape(-1)
    flat_count = count.reshape(-1)
    flat_pt = pt.reshape(-1, 2)
    flat_t = t_hit.reshape(-1)
    n = 0
    for c in range(flat_occ.size):
        if flat_occ[c]:
            n += 1
    pts = np.empty((n, 2))
    conf = np.empty(n)
    q = 0
    for c in range(flat_occ.size):
        if not flat_occ[c]:
            continue
        k = _confidence(t_s, flat_t[c], decay_s)
        if k < min_confidence:
            _forget_cell(flat_occ, flat_ev, flat_count, c)
            continue
        pts[q, 0] = flat_pt[c, 0]
        pts[q, 1] = flat_pt[c, 1]
        conf[q] = k
        q += 1
    return pts[:q].copy(), conf[:q].copy()


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cap_can_bind(top: float, floor: float, speed: float, never_seen: bool,
                 unknown_speed: float) -> bool:  # pragma: no cover (compiled)
    """Whether the unknown-space cap with floor ``floor`` (its ``speed`` over the lever) can bind
    below ``top`` (never-seen space is unknown space too: its cap binds only below the other's)."""
    return not (floor >= top or (never_seen and speed >= unknown_speed))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def capped(cap: float, top: float, floor: float, share: float) -> float:  # pragma: no cover
    """``min(cap, floor + (top − floor)·max(0, 1 − 2·share))`` as Python's builtins take them:
    from ``top`` at no unknown share down to ``floor`` at one half."""
    room = 1.0 - 2.0 * share
    value = floor + (top - floor) * (room if room > 0.0 else 0.0)
    return value if value < cap else cap


@numba.njit(cache=True, nogil=True, error_model="numpy")
def planar_speed_cap(vx: float, vy: float, top: float, unknown_speed: float, never_speed: float,
                     depth: float, sweep_step: float, sweep_local: FloatArray, hx: float, hy: float,
                     px: float, py: float, yaw: float, known_res: float,
                     known_origin: NDArray[np.int64], t_seen: FloatArray, occ_res: float,
                     occ_origin: NDArray[np.int64], occ: NDArray[np.bool_], t_s: float,
                     free_memory_s: float) -> float:  # pragma: no cover (compiled)
    """:meth:`loadshare.obstacles.memory.ObstacleMemory.speed_cap_mps` for a twist (vx, vy) in one
    call: the caps of the unknown and the never-seen share of the space swept along (vx, vy)
    (:func:`swept_counts`, computed once and only when a cap can bind), the plain-float glue of the
    Python code it replaced in its order (its ``math.hypot`` is CPython's: ``_exact_math_kernels``)."""
    if not (math.isfinite(vx) and math.isfinite(vy)) or exact_hypot(vx, vy) < 1e-4:
        return top
    cap = top
    have = False
    unknown_share = 0.0
    never_share = 0.0
    for k in range(2):
        never_seen = k == 1
        speed = never_speed if never_seen else unknown_speed
        floor = speed / 1.0
        if not cap_can_bind(top, floor, speed, never_seen, unknown_speed):
            continue
        if not have:
            have = True
            norm = np.hypot(vx, vy)
            if norm > 1e-9 and math.isfinite(norm) and depth > 0.0:
                n_steps = max(1, math.ceil(depth / sweep_step))
                n, known, never = swept_counts(
                    sweep_local, n_steps, depth, vx / norm, vy / norm, hx, hy, px, py,
                    math.cos(yaw), math.sin(yaw), known_res, known_origin, t_seen, occ_res,
                    occ_origin, occ, t_s, free_memory_s)
                if n != 0:
                    unknown_share = 1.0 - known / n
                    never_share = never / n
        cap = capped(cap, top, floor, never_share if never_seen else unknown_share)
    return cap
