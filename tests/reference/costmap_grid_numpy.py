"""Test-only: the vectorised numpy implementation of :class:`loadshare.costmap.Costmap` as it was
before the per-scan steps were compiled (projection, clipping, world-to-map, clearing, marking,
footprint clearing, window shift and update bounds): same formulas, same float32/float64
operations, whole arrays at a time. Only the inflation queue and the public parameter helpers are
shared with :mod:`loadshare.costmap`; ``tests/test_costmap_grid_kernels.py`` checks the compiled
update against it bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from loadshare.costmap import Observation, costmap_footprint, footprint_radii
from loadshare.costmap._grid_kernels import inflation_queue
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams
from reference.costmap_reference import cost_table, line_cells_flat

FLT_MAX = float(np.finfo(np.float32).max)


def numpy_project_scan(
    scan: ScanInput, pose_laser: tuple[float, float, float], inf_is_valid: bool
) -> Observation:
    """laser_geometry + tf2 in float32, whole arrays at a time."""
    lx, ly, lyaw = pose_laser
    ranges = np.asarray(scan.ranges_m, dtype=np.float64).ravel().astype(np.float32)
    r_min, r_max = np.float32(scan.range_min_m), np.float32(scan.range_max_m)
    if inf_is_valid:
        ranges = np.where(np.isposinf(ranges), np.float32(r_max - np.float32(0.0001)), ranges)
    a_min, inc = float(np.float32(scan.angle_min_rad)), float(np.float32(scan.angle_increment_rad))
    angles = [a_min + float(i) * inc for i in range(ranges.size)]
    cos_sin = np.array([[math.cos(a), math.sin(a)] for a in angles]).reshape(-1, 2)
    with np.errstate(invalid="ignore"):
        keep = (ranges < r_max) & (ranges >= r_min)
    r = ranges[keep].astype(np.float64)
    x_l = (r * cos_sin[keep, 0]).astype(np.float32)
    y_l = (r * cos_sin[keep, 1]).astype(np.float32)
    qz, qw = np.float32(math.sin(lyaw / 2.0)), np.float32(math.cos(lyaw / 2.0))
    tz = np.float32(2.0) * qz
    twz, r00 = tz * qw, np.float32(1.0) - tz * qz
    x_o = np.float32(lx) + (r00 * x_l + (-twz) * y_l)
    y_o = np.float32(ly) + (twz * x_l + r00 * y_l)
    return Observation(np.stack([x_o, y_o], axis=1).astype(np.float32), np.array([lx, ly]))


def _clip_to_map(
    wx: np.ndarray, wy: np.ndarray, ox: float, oy: float, box: tuple[float, float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """raytraceFreespace's clipping of ray ends, in its order (x-min, y-min, x-max, y-max)."""
    x_lo, y_lo, x_hi, y_hi = box
    a, b = wx - ox, wy - oy
    with np.errstate(divide="ignore", invalid="ignore"):
        m = wx < x_lo
        wx, wy = np.where(m, x_lo, wx), np.where(m, oy + b * ((x_lo - ox) / a), wy)
        m = wy < y_lo
        wx, wy = np.where(m, ox + a * ((y_lo - oy) / b), wx), np.where(m, y_lo, wy)
        m = wx > x_hi
        wx, wy = np.where(m, x_hi - 0.001, wx), np.where(m, oy + b * ((x_hi - ox) / a), wy)
        m = wy > y_hi
        wx, wy = np.where(m, ox + a * ((y_hi - oy) / b), wx), np.where(m, y_hi - 0.001, wy)
    return wx, wy


def _touch(bounds: list[float], xs: np.ndarray, ys: np.ndarray) -> None:
    if xs.size:
        bounds[0], bounds[1] = min(bounds[0], float(xs.min())), min(bounds[1], float(ys.min()))
        bounds[2], bounds[3] = max(bounds[2], float(xs.max())), max(bounds[3], float(ys.max()))


class NumpyCostmap:
    """The costmap's update cycle in numpy (the implementation the kernels replaced)."""

    def __init__(self, params: CostmapParams) -> None:
        self.p = params
        self.res = params.resolution_m
        self.sx, self.sy = int(params.width_m / self.res), int(params.height_m / self.res)
        self.origin = np.zeros(2)
        self.layer = np.zeros((self.sy, self.sx), dtype=np.uint8)
        self.master = np.zeros((self.sy, self.sx), dtype=np.uint8)
        self.footprint = costmap_footprint(params.footprint_m, params.footprint_padding_m)
        inscribed, _ = footprint_radii(self.footprint)
        self.cell_inflation = int(max(0.0, math.ceil(params.inflation_radius_m / self.res)))
        self.cell_raytrace = int(max(0.0, math.ceil(params.raytrace_range_m / self.res)))
        n_max = min((self.sx - 1) ** 2 + (self.sy - 1) ** 2, self.cell_inflation**2)
        costs = cost_table(
            np.sqrt(np.arange(n_max + 1.0)), self.res, inscribed, params.cost_scaling_factor
        )
        zero = np.flatnonzero(costs == 0)
        self.queue_costs = np.ascontiguousarray(costs[: int(zero[0]) if zero.size else costs.size])
        self.need_reinflation = True
        self.last_bounds = (-FLT_MAX, -FLT_MAX, FLT_MAX, FLT_MAX)

    def world_to_map(self, wx: np.ndarray, wy: np.ndarray) -> tuple[np.ndarray, ...]:
        ox, oy = self.origin
        ok = (wx >= ox) & (wy >= oy)
        mx = np.where(ok, (wx - ox) / self.res, 0.0).astype(np.int64)
        my = np.where(ok, (wy - oy) / self.res, 0.0).astype(np.int64)
        ok &= (mx < self.sx) & (my < self.sy)
        return ok, mx, my

    def enforce_bounds(self, wx: float, wy: float) -> tuple[int, int]:
        cells = []
        for w, origin, size in ((wx, self.origin[0], self.sx), (wy, self.origin[1], self.sy)):
            if w < origin:
                cells.append(0)
            elif w >= self.res * size + origin:
                cells.append(size - 1)
            else:
                cells.append(int((w - origin) / self.res))
        return cells[0], cells[1]

    def update(self, pose: ArrayLike, observations: list[Observation]) -> None:
        rx, ry, ryaw = (float(v) for v in np.asarray(pose, dtype=np.float64))
        size_mx, size_my = (self.sx - 1 + 0.5) * self.res, (self.sy - 1 + 0.5) * self.res
        self.update_origin(rx - size_mx / 2, ry - size_my / 2)
        bounds = [1e30, 1e30, -1e30, -1e30]
        for obs in observations:
            if obs.clearing:
                self.raytrace(obs, bounds)
        for obs in observations:
            if obs.marking:
                self.mark(obs, bounds)
        footprint = None
        if self.p.footprint_clearing_enabled:
            c, s = math.cos(ryaw), math.sin(ryaw)
            fx, fy = self.footprint[:, 0], self.footprint[:, 1]
            footprint = np.stack([rx + (fx * c - fy * s), ry + (fx * s + fy * c)], axis=1)
            _touch(bounds, footprint[:, 0], footprint[:, 1])
        box = self.inflation_bounds(bounds)
        x0, y0 = self.enforce_bounds(box[0], box[1])
        xn, yn = self.enforce_bounds(box[2], box[3])
        x0, y0 = max(0, x0), max(0, y0)
        xn, yn = min(self.sx, xn + 1), min(self.sy, yn + 1)
        if xn < x0 or yn < y0:
            return
        self.master[y0:yn, x0:xn] = 0
        if footprint is not None:
            self.clear_footprint(footprint)
        view = self.master[y0:yn, x0:xn]
        np.maximum(view, self.layer[y0:yn, x0:xn], out=view)
        r = self.cell_inflation
        if r > 0 and self.queue_costs.size > 0:
            i0, j0 = max(0, x0 - r), max(0, y0 - r)
            i1, j1 = min(self.sx, xn + r), min(self.sy, yn + r)
            inflation_queue(self.master, i0, j0, i1, j1, self.queue_costs)

    def update_origin(self, new_ox: float, new_oy: float) -> None:
        cell_ox = int((new_ox - self.origin[0]) / self.res)
        cell_oy = int((new_oy - self.origin[1]) / self.res)
        if cell_ox == 0 and cell_oy == 0:
            return
        self.origin = np.array(
            [self.origin[0] + cell_ox * self.res, self.origin[1] + cell_oy * self.res]
        )
        sx, sy = self.sx, self.sy
        lx, ly = min(max(cell_ox, 0), sx), min(max(cell_oy, 0), sy)
        ux, uy = min(max(cell_ox + sx, 0), sx), min(max(cell_oy + sy, 0), sy)
        for grid in (self.layer, self.master):
            overlap = grid[ly:uy, lx:ux].copy()
            grid[...] = 0
            grid[ly - cell_oy : uy - cell_oy, lx - cell_ox : ux - cell_ox] = overlap

    def raytrace(self, obs: Observation, bounds: list[float]) -> None:
        ox, oy = float(obs.origin_odom[0]), float(obs.origin_odom[1])
        ok0, sx0, sy0 = self.world_to_map(np.array([ox]), np.array([oy]))
        if not ok0[0]:
            return
        _touch(bounds, np.array([ox]), np.array([oy]))
        if obs.points_odom.shape[0] == 0:
            return
        wx = obs.points_odom[:, 0].astype(np.float64)
        wy = obs.points_odom[:, 1].astype(np.float64)
        x_lo, y_lo = float(self.origin[0]), float(self.origin[1])
        x_hi, y_hi = x_lo + self.sx * self.res, y_lo + self.sy * self.res
        out = (wx < x_lo) | (wy < y_lo) | (wx > x_hi) | (wy > y_hi)
        if out.any():
            wx[out], wy[out] = _clip_to_map(wx[out], wy[out], ox, oy, (x_lo, y_lo, x_hi, y_hi))
        ok, x1, y1 = self.world_to_map(wx, wy)
        if not ok.any():
            return
        wx, wy = wx[ok], wy[ok]
        cells = line_cells_flat(sx0[0], sy0[0], x1[ok], y1[ok], self.sx, self.cell_raytrace)
        self.layer.reshape(-1)[cells] = 0
        dx, dy = wx - ox, wy - oy
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.minimum(1.0, self.p.raytrace_range_m / np.hypot(dx, dy))
        scale[np.isnan(scale)] = 1.0  # std::min(1.0, NaN) is 1.0
        _touch(bounds, ox + dx * scale, oy + dy * scale)

    def mark(self, obs: Observation, bounds: list[float]) -> None:
        if obs.points_odom.shape[0] == 0:
            return
        px = obs.points_odom[:, 0].astype(np.float64)
        py = obs.points_odom[:, 1].astype(np.float64)
        ox, oy = float(obs.origin_odom[0]), float(obs.origin_odom[1])
        sq_range = self.p.obstacle_range_m * self.p.obstacle_range_m
        ok, mx, my = self.world_to_map(px, py)
        ok &= (px - ox) * (px - ox) + (py - oy) * (py - oy) < sq_range
        if ok.any():
            self.layer.reshape(-1)[my[ok] * self.sx + mx[ok]] = 254
            _touch(bounds, px[ok], py[ok])

    def clear_footprint(self, footprint: np.ndarray) -> None:
        ok, mx, my = self.world_to_map(footprint[:, 0], footprint[:, 1])
        if not ok.all() or len(footprint) < 3:
            return
        nxt = np.roll(np.arange(len(mx)), -1)
        outline = line_cells_flat(mx, my, mx[nxt], my[nxt], self.sx).astype(np.int64)
        xs, ys = outline % self.sx, outline // self.sx
        x_min = int(xs.min())
        lo = np.full(int(xs.max()) - x_min + 1, self.sy, dtype=np.int64)
        hi = np.full(lo.size, -1, dtype=np.int64)
        np.minimum.at(lo, xs - x_min, ys)
        np.maximum.at(hi, xs - x_min, ys)
        rows = np.arange(int(lo.min()), int(hi.max()) + 1)[:, None]
        jj, cc = np.nonzero((rows >= lo[None, :]) & (rows <= hi[None, :]))
        self.layer.reshape(-1)[(jj + int(lo.min())) * self.sx + cc + x_min] = 0

    def inflation_bounds(self, bounds: list[float]) -> list[float]:
        last, self.last_bounds = self.last_bounds, (bounds[0], bounds[1], bounds[2], bounds[3])
        if self.need_reinflation:
            self.need_reinflation = False
            return [-FLT_MAX, -FLT_MAX, FLT_MAX, FLT_MAX]
        r = self.p.inflation_radius_m
        return [
            min(last[0], bounds[0]) - r,
            min(last[1], bounds[1]) - r,
            max(last[2], bounds[2]) + r,
            max(last[3], bounds[3]) + r,
        ]
