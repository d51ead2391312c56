"""Obstacle memory in the odom frame: fused front and rear scans, decay out of view, unknown space.

The thesis' costmap forgets everything that leaves the front LIDAR's view. This memory keeps, in a
square window of ``memory_window_m`` that rolls with the robot in whole cells:

* obstacle cells: each holds the running mean of the hits that fell into it (float64, so the point
  is not snapped to the cell centre), the time of its last hit and occupancy evidence in log-odds
  (OctoMap's inverse sensor model: +0.85 per scan that hits it, −0.41 per scan whose beams pass
  ``clear_margin_m`` beyond its point, clamped to [−2, 1.7]). A cell counts as occupied from two
  hits net of misses: a cell hit once by a noise tail in front of a wall never counts, a real
  obstacle does after two scans, a moved one is cleared after two scans see through it. The
  confidence of an occupied cell is ``exp(−age / memory_decay_s)`` with the time since its last
  hit (out of view it is not hit); below ``memory_min_confidence`` it is forgotten.
* a coarser seen/unknown grid: the time each cell was last inside a LIDAR's visible region. Space
  never seen (or not seen for ``free_memory_s``) is *unknown*, not free; :meth:`speed_cap_mps`
  turns the unknown fraction of the space ahead of the footprint into a speed limit.

Ranges are smoothed across neighbouring beams first (:func:`smooth_ranges`): with the UST-10LX's
σ ≈ 4 cm a wall point otherwise jitters by centimetres from scan to scan. Any number of LIDARs
feed the same memory, each with its pose in ``base_link``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare._blas_kernels import points_from_frame
from loadshare.errors import InputError
from loadshare.io_types import FloatArray, ScanInput
from loadshare.obstacles._memory_kernels import (
    N_INSERT_CONSTS,
    cap_can_bind,
    capped,
    forget_decayed,
    insert_scan_kernel,
    planar_speed_cap,
    remembered_points,
    smooth_ranges_kernel,
    swept_counts,
)
from loadshare.obstacles.human_mask import masked_partner
from loadshare.params import FieldParams

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

# OctoMap's inverse sensor model in log-odds (p_hit 0.7, p_miss 0.4, lower clamp 0.12). A cell is
# occupied after two hits net of misses; the upper clamp of two hits lets two scans that see through
# a cell clear it.
LOG_ODDS_HIT = math.log(0.7 / 0.3)
LOG_ODDS_MISS = math.log(0.4 / 0.6)
LOG_ODDS_MIN = math.log(0.12 / 0.88)
LOG_ODDS_MAX = 2.0 * LOG_ODDS_HIT
OCCUPIED_LOG_ODDS = 1.5 * LOG_ODDS_HIT
_SWEEP_STEP_M = 0.1  # sample spacing of the unknown-space check
_MAX_GRAZING_STRETCH = 10.0


def smooth_ranges(ranges_m: FloatArray, valid: BoolArray, half_window: int,
                  edge_m: float) -> FloatArray:
    """Edge-preserving smoothing across beams: the mean of the neighbours near the window's median.

    The median of the valid ranges in a window of ``2·half_window + 1`` beams is robust to a noise
    tail and to a depth edge; the mean of the window's ranges within ``edge_m`` of that median then
    averages the noise of one surface without mixing in another.

    Args:
        ranges_m: (N,) ranges [m].
        valid: (N,) which ranges are measurements (the others are returned unchanged).
        half_window: neighbours on each side [beams]; 0 returns a copy.
        edge_m: neighbours farther than this from the median are left out [m].
    """
    r = np.asarray(ranges_m, dtype=np.float64)
    if half_window <= 0 or r.size == 0:
        return r.copy()
    # A compiled loop over the beams: the window's valid ranges sorted, their median, and the mean
    # of those within edge_m of it, summed as numpy sums a row (the window, zeros for the others).
    return smooth_ranges_kernel(np.ascontiguousarray(r.ravel()),
                                np.ascontiguousarray(np.asarray(valid, dtype=np.bool_).ravel()),
                                int(half_window), float(edge_m)).reshape(r.shape)


def _compose(pose_odom: FloatArray, pose_base: FloatArray) -> FloatArray:
    c, s = math.cos(pose_odom[2]), math.sin(pose_odom[2])
    return np.array([pose_odom[0] + c * pose_base[0] - s * pose_base[1],
                     pose_odom[1] + s * pose_base[0] + c * pose_base[1],
                     pose_odom[2] + pose_base[2]])


class _Window:
    """A square grid of ``n`` × ``n`` cells of size ``res`` whose lower-left cell index is ``origin``."""

    def __init__(self, res_m: float, size_m: float) -> None:
        self.res = res_m
        self.n = max(4, 2 * math.ceil(0.5 * size_m / res_m))
        self.origin = np.array([-(self.n // 2), -(self.n // 2)], dtype=np.int64)

    def cell(self, xy: FloatArray) -> tuple[IntArray, BoolArray]:
        """Local (i, j) of each point (N, 2) and whether it lies inside the window."""
        ij = np.floor(xy / self.res).astype(np.int64) - self.origin
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < self.n) & (ij[:, 1] >= 0) & (ij[:, 1] < self.n)
        return ij, inside

    def recenter(self, xy: FloatArray, layers: list[NDArray[np.generic]], fills: list[float]) -> None:
        """Move the window in whole cells once ``xy`` leaves its central half; shift the layers."""
        x, y = np.asarray(xy, dtype=np.float64).tolist()
        if math.isfinite(x + y):  # the test in Python ints (floor, then the origin's offset)
            oi, oj = self.origin.tolist()
            half, quarter = self.n // 2, self.n // 4
            if (abs(math.floor(x / self.res) - oi - half) <= quarter
                    and abs(math.floor(y / self.res) - oj - half) <= quarter):
                return
        here = np.floor(np.asarray(xy) / self.res).astype(np.int64) - self.origin
        if np.all(np.abs(here - self.n // 2) <= self.n // 4):
            return
        si, sj = (int(v) for v in here - self.n // 2)
        overlap = abs(si) < self.n and abs(sj) < self.n
        src = (slice(max(si, 0), self.n + min(si, 0)), slice(max(sj, 0), self.n + min(sj, 0)))
        dst = (slice(max(-si, 0), self.n - max(si, 0)), slice(max(-sj, 0), self.n - max(sj, 0)))
        for layer, fill in zip(layers, fills, strict=True):
            kept = layer[src].copy() if overlap else None
            layer[...] = fill
            if kept is not None:
                layer[dst] = kept
        self.origin = self.origin + np.array([si, sj])


class ObstacleMemory:
    """Odom-frame obstacle memory fed by one or more LIDARs (see the module docstring).

    Args:
        params: the field parameters (memory, unknown-space and human-mask groups).
        footprint_half_extents_m: (hx, hy) of the base rectangle [m], for the unknown-space check.
    """

    def __init__(self, params: FieldParams,
                 footprint_half_extents_m: tuple[float, float] = (0.48, 0.40)) -> None:
        self.params = params
        self.half_extents_m = footprint_half_extents_m
        r_cells = math.ceil(params.known_range_m / params.known_resolution_m)
        g = np.arange(-r_cells, r_cells + 1)
        di, dj = np.meshgrid(g, g, indexing="ij")
        disc = di * di + dj * dj <= r_cells * r_cells
        self._disc = np.column_stack([di[disc], dj[disc]])  # known-grid cells around a LIDAR
        self._count_cap = max(1, round(1.0 / params.point_smoothing))
        # insert_scan_kernel's constants (_memory_kernels.K_*, in that order)
        self._insert_consts = np.array([
            params.mark_range_m, params.clear_margin_m, _MAX_GRAZING_STRETCH, LOG_ODDS_MISS,
            LOG_ODDS_MIN, OCCUPIED_LOG_ODDS, LOG_ODDS_HIT, LOG_ODDS_MAX, params.known_range_m,
            params.human_mask_radius_m], dtype=np.float64)
        assert self._insert_consts.size == N_INSERT_CONSTS
        self._sweep_local = self._sweep_pattern()
        self._turn_sweeps: dict[float, tuple[FloatArray, IntArray, IntArray]] = {}
        self._angles_key: tuple[int, float, float] | None = None
        self._angles: FloatArray = np.zeros(0)
        self.reset()

    def reset(self) -> None:
        """Forget everything: no obstacles, and all space unknown."""
        p = self.params
        self._occ_win = _Window(p.memory_resolution_m, p.memory_window_m)
        self._known_win = _Window(p.known_resolution_m, p.memory_window_m)
        n, nk = self._occ_win.n, self._known_win.n
        self._occ = np.zeros((n, n), dtype=bool)
        self._evidence = np.zeros((n, n))
        self._pt = np.zeros((n, n, 2))
        self._count = np.zeros((n, n), dtype=np.int64)  # scans that hit the cell (capped); 0: never
        self._t_hit = np.full((n, n), -np.inf)
        self._t_seen = np.full((nk, nk), -np.inf)

    # ------------------------------------------------------------------ scans
    def insert_scan(self, scan: ScanInput, pose_odom: ArrayLike, laser_pose_base: ArrayLike,
                    human_xy_odom: ArrayLike | None = None) -> int:
        """Fuse one LaserScan: evidence against what its beams see through, for what they hit.

        Args:
            scan: the scan (REP 117 values; ``scan.stamp_s`` is the time of the observation).
            pose_odom: (3,) base pose (x, y, yaw) in ``odom`` when the scan was taken [m, m, rad].
            laser_pose_base: (3,) pose (x, y, yaw) of that LIDAR's frame in ``base_link``.
            human_xy_odom: (2,) where the human partner stands (hits within
                ``human_mask_radius_m`` are not marked), or None (no kinematics: nothing masked).

        Returns:
            The number of hits marked.

        Raises:
            InputError: a pose is not 3 finite numbers.
        """
        pose = np.asarray(pose_odom, dtype=np.float64)
        lp_base = np.asarray(laser_pose_base, dtype=np.float64)
        if pose.shape != (3,) or lp_base.shape != (3,) or not (
                np.all(np.isfinite(pose)) and np.all(np.isfinite(lp_base))):
            raise InputError("pose_odom and laser_pose_base: must be 3 finite numbers (x, y, yaw) each")
        p = self.params
        now = float(scan.stamp_s)
        r = np.asarray(scan.ranges_m, dtype=np.float64).ravel()
        angles = self._beam_angles(r.size, float(scan.angle_min_rad), float(scan.angle_increment_rad))
        lp = _compose(pose, lp_base)
        self._recenter(pose[:2])
        partner = masked_partner(human_xy_odom, p.human_mask_radius_m)  # (None: nobody masked)
        hx, hy = (0.0, 0.0) if partner is None else partner
        occ_win, known_win = self._occ_win, self._known_win
        lx, ly, lyaw = lp.tolist()
        # One compiled call (_memory_kernels.insert_scan_kernel), in this order: the beams (a
        # measurement is finite within [range_min, range_max), smoothed (smooth_ranges); what each
        # beam says about visibility: free up to its range, +Inf (no return) up to any range, -Inf
        # and NaN nothing; the hits within mark_range_m in odom); a miss for each cell ever hit
        # that the beam nearest in bearing (and its neighbours) passes beyond by clear_margin_m (a
        # beam meeting a surface at a grazing angle α ends δ / sin α beyond a point δ in front of
        # it: the neighbours give cot α = |dr/dθ| / r, and the margin is stretched by 1 / sin α, at
        # most 10×); the cells of the disc about the LIDAR that its beams reach (+ half a cell),
        # within range, stamped seen; the hits away from the partner folded into their cells (the
        # mean of a cell's hits of this scan enters its point as a running mean, a moving average
        # once capped, one hit of evidence).
        return int(insert_scan_kernel(
            np.ascontiguousarray(r), float(scan.range_min_m), float(scan.range_max_m),
            int(p.beam_window), float(p.beam_edge_m), angles, float(scan.angle_min_rad),
            float(scan.angle_increment_rad), lx, ly, lyaw, now, self._insert_consts, self._count,
            self._pt, self._evidence, self._occ, self._t_hit, occ_win.res, occ_win.origin,
            self._count_cap, self._t_seen, self._disc,
            math.floor(lx / known_win.res) - int(known_win.origin[0]),
            math.floor(ly / known_win.res) - int(known_win.origin[1]), known_win.origin,
            known_win.res, partner is not None, hx, hy))

    def _beam_angles(self, n: int, angle_min: float, inc: float) -> FloatArray:
        if (n, angle_min, inc) != self._angles_key:
            self._angles = np.asarray(angle_min + inc * np.arange(n), dtype=np.float64)
            self._angles_key = (n, angle_min, inc)
        return self._angles

    def _recenter(self, xy: FloatArray) -> None:
        self._occ_win.recenter(xy, [self._occ, self._evidence, self._pt, self._count, self._t_hit],
                               [0.0, 0.0, 0.0, 0.0, -np.inf])
        self._known_win.recenter(xy, [self._t_seen], [-np.inf])

    # ------------------------------------------------------------------ queries
    def forget(self, t_s: float) -> None:
        """Forget the cells whose confidence has fallen below ``memory_min_confidence`` at ``t_s``:
        what :meth:`points` does to the memory, without gathering the points (a scan that is not
        the cycle's last needs no point set, but the next one must find the same memory)."""
        forget_decayed(self._occ, self._evidence, self._count, self._t_hit, float(t_s),
                       float(self.params.memory_decay_s), float(self.params.memory_min_confidence))

    def points(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """The remembered obstacle points and their confidence at time ``t_s``.

        Cells whose confidence has fallen below ``memory_min_confidence`` are forgotten here.

        Returns:
            (M, 2) points in ``odom`` [m] and (M,) confidences in (0, 1].
        """
        # a compiled loop over the cells, in their flat order
        return remembered_points(self._occ, self._evidence, self._count, self._pt, self._t_hit,
                                 float(t_s), float(self.params.memory_decay_s),
                                 float(self.params.memory_min_confidence))

    def is_never_seen(self, xy_odom: ArrayLike) -> BoolArray:
        """Whether each point (N, 2) has never been inside a LIDAR's seen region (nor an obstacle)."""
        xy = np.asarray(xy_odom, dtype=np.float64).reshape(-1, 2)
        ij, inside = self._known_win.cell(xy)
        out = np.ones(len(xy), dtype=bool)
        out[inside] = np.isneginf(self._t_seen[ij[inside, 0], ij[inside, 1]])
        oij, oin = self._occ_win.cell(xy)
        out[oin] &= ~self._occ[oij[oin, 0], oij[oin, 1]]
        return out

    def is_known(self, xy_odom: ArrayLike, t_s: float) -> BoolArray:
        """Whether each point (N, 2) was seen within ``free_memory_s`` or is a remembered obstacle."""
        xy = np.asarray(xy_odom, dtype=np.float64).reshape(-1, 2)
        ij, inside = self._known_win.cell(xy)
        out = np.zeros(len(xy), dtype=bool)
        out[inside] = (t_s - self._t_seen[ij[inside, 0], ij[inside, 1]]) <= self.params.free_memory_s
        oij, oin = self._occ_win.cell(xy)
        out[oin] |= self._occ[oij[oin, 0], oij[oin, 1]]
        return out

    def _sweep_pattern(self) -> FloatArray:
        """Points on the footprint's outline, about ``_SWEEP_STEP_M`` apart (base_link) [m]."""
        hx, hy = self.half_extents_m
        xs = np.linspace(-hx, hx, max(2, math.ceil(2 * hx / _SWEEP_STEP_M) + 1))
        ys = np.linspace(-hy, hy, max(2, math.ceil(2 * hy / _SWEEP_STEP_M) + 1))
        return np.vstack([np.column_stack([xs, np.full_like(xs, sy)]) for sy in (hy, -hy)]
                         + [np.column_stack([np.full_like(ys, sx), ys]) for sx in (hx, -hx)])

    def unknown_fraction(self, pose_odom: ArrayLike, direction_base_xy: ArrayLike, t_s: float,
                         never_seen: bool = False) -> float:
        """Unknown share of the space the footprint sweeps moving ``unknown_lookahead_m`` that way.

        With ``never_seen`` the share that no LIDAR has ever seen (a subset of the unknown).

        Args:
            pose_odom: (3,) base pose [m, m, rad].
            direction_base_xy: (2,) direction of motion in ``base_link`` axes (any length > 0).
            t_s: now [s].

        Returns:
            A number in [0, 1]; 0 when the direction is zero or the lookahead is 0.
        """
        unknown, never = self._swept_fractions(pose_odom, direction_base_xy, t_s)
        return never if never_seen else unknown

    def _swept_fractions(self, pose_odom: ArrayLike, direction_base_xy: ArrayLike,
                         t_s: float) -> tuple[float, float]:
        """(unknown share, never-seen share) of :meth:`unknown_fraction`, from one sweep."""
        ux, uy = np.asarray(direction_base_xy, dtype=np.float64).ravel()[:2].tolist()
        norm = float(np.hypot(ux, uy))
        depth = self.params.unknown_lookahead_m
        if not (norm > 1e-9 and math.isfinite(norm)) or depth <= 0.0:
            return 0.0, 0.0
        n_steps = max(1, math.ceil(depth / _SWEEP_STEP_M))
        hx, hy = self.half_extents_m
        pose = np.asarray(pose_odom, dtype=np.float64)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        # one compiled call: the swept points, in odom, and their counts
        n, known, never = swept_counts(
            self._sweep_local, n_steps, float(depth), ux / norm, uy / norm, float(hx), float(hy),
            float(pose[0]), float(pose[1]), c, s, self._known_win.res, self._known_win.origin,
            self._t_seen, self._occ_win.res, self._occ_win.origin, self._occ, float(t_s),
            float(self.params.free_memory_s))
        if n == 0:
            return 0.0, 0.0
        return 1.0 - known / n, never / n

    def speed_cap_mps(self, pose_odom: ArrayLike, twist_base: ArrayLike, t_s: float,
                      max_speed_mps: float = 1.1) -> float:
        """Planar speed limit for moving along ``twist_base`` (vx, vy, ...) toward unknown space.

        Falls linearly from ``max_speed_mps`` (nothing unknown ahead) to ``unknown_speed_mps`` (half
        or more of the swept space unknown), and likewise to ``never_seen_speed_mps`` with the share
        never seen at all; the lower of the two. Apply it by scaling (vx, vy) down to the cap.

        Returns:
            The cap [m/s]; ``max_speed_mps`` when the twist has no planar direction.
        """
        tw = np.asarray(twist_base, dtype=np.float64).ravel()
        if tw.size < 2:
            return float(max_speed_mps)
        vx, vy = tw[:2].tolist()
        pose = np.asarray(pose_odom, dtype=np.float64)
        hx, hy = self.half_extents_m
        p = self.params
        # one compiled call: the law of _cap_law on the shares of _swept_fractions (one sweep,
        # only when a cap can bind), with the same arithmetic
        return planar_speed_cap(
            vx, vy, float(max_speed_mps), p.unknown_speed_mps, p.never_seen_speed_mps,
            float(p.unknown_lookahead_m), _SWEEP_STEP_M, self._sweep_local, float(hx), float(hy),
            float(pose[0]), float(pose[1]), float(pose[2]), self._known_win.res,
            self._known_win.origin, self._t_seen, self._occ_win.res, self._occ_win.origin,
            self._occ, float(t_s), float(p.free_memory_s))

    def _cap_law(self, top: float, lever_m: float, fraction: Callable[[bool], float]) -> float:
        """The unknown-space law of the caps: from ``top`` down to each cap's floor
        ``speed / lever_m`` as its share ``fraction(never_seen)`` of the swept space grows to one
        half; the lower of the two (a share is only asked for when its cap can bind). The yaw-rate
        cap calls it; the planar cap runs the same steps (``cap_can_bind``, ``capped``) compiled,
        inside ``planar_speed_cap``. Here they run as plain Python (their ``py_func``, the same
        source): the yaw-rate cap is computed only while turning fast, and a kernel first needed
        then would be compiled inside a control cycle of a fresh install."""
        cap = top
        unknown_speed = self.params.unknown_speed_mps
        for never_seen, v in ((False, unknown_speed), (True, self.params.never_seen_speed_mps)):
            floor = v / lever_m
            if cap_can_bind.py_func(top, floor, v, never_seen, unknown_speed):
                cap = capped.py_func(cap, top, floor, fraction(never_seen))
        return cap

    def unknown_fraction_turning(self, pose_odom: ArrayLike, yaw_rate_radps: float, t_s: float,
                                 never_seen: bool = False) -> float:
        """Unknown share of the space the footprint's outline sweeps turning in place that way.

        The outline turns by up to ``unknown_lookahead_m / r`` (``r`` the corner radius), so its
        corners travel the same lookahead as the planar check's; the points that leave the
        footprint's present rectangle are checked, per quadrant of the outline (each corner sweeps
        its own space: a rear corner turning into the blind zone behind the robot is not averaged
        away by a front corner turning through seen space). With ``never_seen`` the never-seen share.

        Returns:
            The largest quadrant's share, in [0, 1]; 0 when the yaw rate is zero or the lookahead is 0.
        """
        w = float(yaw_rate_radps)
        depth = self.params.unknown_lookahead_m
        if not (abs(w) > 1e-9 and math.isfinite(w)) or depth <= 0.0:
            return 0.0
        cand, quadrant, n = self._turn_sweep(math.copysign(1.0, w))
        if cand.size == 0:
            return 0.0
        pose = np.asarray(pose_odom, dtype=np.float64)
        cp, sp = math.cos(pose[2]), math.sin(pose[2])
        xy = np.empty_like(cand)
        points_from_frame(cand, float(pose[0]), float(pose[1]), cp, sp, -sp, cp, xy)
        unknown = self.is_never_seen(xy) if never_seen else ~self.is_known(xy, t_s)
        k = np.bincount(quadrant, weights=unknown.astype(np.float64), minlength=4)
        return float(np.max(k[n > 0] / n[n > 0]))

    def _turn_sweep(self, sign: float) -> tuple[FloatArray, IntArray, IntArray]:
        """The outline's points turned by the lookahead's angles one way, outside the footprint
        (base_link), the outline quadrant of each and the count per quadrant (cached per sign)."""
        cached = self._turn_sweeps.get(sign)
        if cached is not None:
            return cached
        depth = self.params.unknown_lookahead_m
        hx, hy = self.half_extents_m
        n_steps = max(1, math.ceil(depth / _SWEEP_STEP_M))
        angles = sign * (depth / math.hypot(hx, hy)) * np.arange(1, n_steps + 1) / n_steps
        c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
        px, py = self._sweep_local[:, 0][None, :], self._sweep_local[:, 1][None, :]
        cand = np.stack([c * px - s * py, s * px + c * py], axis=-1)
        # the outline's quadrant each swept point comes from: each corner answers for itself
        quadrant = np.broadcast_to((px > 0) * 2 + (py > 0), cand.shape[:2]).reshape(-1)
        cand = cand.reshape(-1, 2)
        out = (np.abs(cand[:, 0]) > hx) | (np.abs(cand[:, 1]) > hy)
        swept = (cand[out], quadrant[out].astype(np.int64), np.bincount(quadrant[out], minlength=4))
        self._turn_sweeps[sign] = swept
        return swept

    def yaw_rate_cap_radps(self, pose_odom: ArrayLike, yaw_rate_radps: float, t_s: float,
                           max_yaw_rate_radps: float) -> float:
        """Yaw-rate limit for turning the footprint's corners into unknown space [rad/s].

        The planar cap's law on the corners' speed ``|ω|·r`` (``r`` the corner radius): from
        ``max_yaw_rate_radps`` (nothing unknown in the swept space) down to ``unknown_speed_mps / r``
        (half or more of it unknown), and likewise to ``never_seen_speed_mps / r``; the lower of the
        two. A robot without a rear LIDAR otherwise swings its rear corners through space it has
        never seen at ``ω·r`` (0.65 m/s at 1 rad/s), where no planar cap looks.

        Returns:
            The cap [rad/s]; ``max_yaw_rate_radps`` when ``|ω|`` is at or below the lower floor
            (no cap can bind there, so none is computed).
        """
        w = float(yaw_rate_radps)
        r = math.hypot(*self.half_extents_m)
        floor = min(self.params.unknown_speed_mps, self.params.never_seen_speed_mps) / r
        if not math.isfinite(w) or abs(w) < 1e-4 or abs(w) <= floor:
            # no cap can bind below its floor: not computed (the controller compares |ω| with it)
            return float(max_yaw_rate_radps)
        return self._cap_law(
            float(max_yaw_rate_radps), r,
            lambda never_seen: self.unknown_fraction_turning(pose_odom, w, t_s, never_seen))
