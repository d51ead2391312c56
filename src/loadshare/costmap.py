"""Thesis-mode local costmap with ROS costmap_2d semantics, cell for cell (6.1.2, Table 6.2).

One :class:`Costmap` is what the thesis' ``move_base`` local costmap was (SPEC §5.3): a rolling
window, an obstacle layer (LaserScan marking and clearing) and an inflation layer, combined into a
master grid of internal costs 0–255 and published as 0–100. Each behaviour below is replicated from
the ROS 1 noetic sources (ros-planning/navigation ``costmap_2d``, ros-perception ``laser_geometry``,
``tf2_sensor_msgs``), vectorised with numpy/scipy; brackets name the C++ function.

Grid convention: ``costs[j, i]``, ``i`` along odom x, ``j`` along odom y (costmap_2d's index
``j·size_x + i``). Cell (i, j) covers ``[origin + i·res, origin + (i + 1)·res)`` in x, likewise y.

* Size ``(unsigned)(width / res)`` cells [Costmap2DROS::reconfigureCB]; the size used for
  centring is ``(size − 1 + 0.5)·res`` = 2.985 m [Costmap2D::getSizeInMetersX].
* Rolling window: the origin is (0, 0) before the first update (``origin_x/y`` defaults). Each
  update asks for ``robot − size_in_meters/2`` and moves by ``int((new − old)/res)`` whole cells,
  truncating toward zero, keeping overlapping cells and freeing the rest [LayeredCostmap::updateMap,
  ObstacleLayer::updateBounds, Costmap2D::updateOrigin]. The origin therefore depends on history:
  from rest at (0, 0) it becomes (−1.47, −1.47) with the robot in cell 49.
* World to cell ``(int)((w − origin)/res)``, rejected below the origin or at/after the size
  [Costmap2D::worldToMap]; cell centre ``origin + (i + 0.5)·res`` [Costmap2D::mapToWorld].
* LaserScan projection [LaserProjection::projectLaser_]: ranges and angles are float32 message
  fields; beam i points at ``double(angle_min) + i·double(angle_increment)`` (a negative increment
  just sweeps the other way), cos/sin in double (cached per scan geometry like ``co_sine_map_``). A
  beam is a point only if ``range < range_max and range >= range_min`` in float32: NaN, ±Inf, driver
  error codes below ``range_min`` and values exactly at ``range_max`` neither mark nor clear
  (REP 117). Points are float32. With ``inf_is_valid`` (obstacle layer default false) +Inf first
  becomes ``range_max − 0.0001f`` [ObstacleLayer::laserScanValidInfCallback]: it clears, and marks
  only within obstacle range.
* Laser to odom [tf2::doTransform(PointCloud2)]: ``Eigen::Translation3f · Eigen::Quaternionf`` from
  the float32 quaternion and translation, applied in float32; the sensor origin is the laser
  position in double [ObservationBuffer::bufferCloud].
* All clearing observations are traced before any marking observation marks
  [ObstacleLayer::updateBounds]: a scan's own hits survive its clearing.
* Clearing [ObstacleLayer::raytraceFreespace]: none at all if the sensor origin is off the map;
  each end is clipped to the map in the order x-min, y-min, x-max (to ``end − 0.001``), y-max, then
  costmap_2d's Bresenham runs from the origin cell to the end cell inclusive, limited to
  ``ceil(raytrace_range/res)`` cells [Costmap2D::raytraceLine, bresenham2D, cellDistance]. Rays are
  traced in closed form for all of them at once (:func:`ray_offsets`) and cached by (Δi, Δj).
* Marking: a point marks LETHAL (254) iff its squared distance to the sensor origin is
  ``< obstacle_range²`` and it lies on the map.
* Footprint [Costmap2DROS, footprint.cpp]: written to the parameter server with ``ostream``'s 6
  significant digits, parsed back as float32 [writeFootprintToParam, parseVVF], padded by
  ``sign0(v)·footprint_padding`` [padFootprint]; inscribed/circumscribed radius are the min/max of
  vertex and edge distances [calculateMinAndMaxDistances]: 0.4000000060 and 0.6248199696 m here.
* Footprint clearing [ObstacleLayer::updateCosts, Costmap2D::setConvexPolygonCost]: in the obstacle
  layer only (so it persists), the footprint polygon at the robot pose is rasterised (Bresenham
  outline, then convexFillCells' column walk over the stably x-sorted outline) and set FREE; if any
  vertex is off the map nothing is cleared. Obstacle-layer cells are only 0 or 254 here, so only
  lethal marks go. The master still inflates the cells under the robot afterwards.
* Update bounds [touch, updateRaytraceBounds, InflationLayer::updateBounds]: the obstacle layer
  touches the sensor origin, every clipped ray end (limited to raytrace range), every marked point
  and every footprint vertex; the inflation layer makes the first update full-map and later ones the
  union with the previous obstacle bounds grown by ``inflation_radius``. Only that box of the master
  is reset and refilled from the obstacle layer by maximum [CostmapLayer::updateWithMax]; outside
  it the master keeps its shifted previous values. With the thesis' 2 m radius the box is always
  the whole window.
* Inflation [InflationLayer::updateCosts, computeCost]: seeds are the master's LETHAL cells in the
  box grown by ``ceil(inflation_radius/res)`` cells. costmap_2d propagates a wavefront in which a
  cell inherits the obstacle of the neighbour that reached it first; its cost is computed from the
  distance ``d`` [cells] to *that* obstacle: 254 at 0, 253 while ``d·res ≤ r_inscribed``, else
  ``(uint8)(252·exp(−w·(d·res − r_inscribed)))``, written as ``max(old, cost)``: nearest obstacle,
  never summed. That distance is usually the exact Euclidean one, but not always: with noisy or
  cluttered scans a good share of updates (3–40 % in the tests' scenes) has a few cells a few
  units cheaper than an exact EDT makes them, contrary to SPEC §5.3's remark; :class:`_Wavefront`
  reproduces the wavefront.
* Publishing [Costmap2DPublisher]: 0→0, 253→99, 254→100, 255→−1, i→1+⌊97(i−1)/251⌋; the published
  origin is ``mapToWorld(0, 0) − res/2``.

Not replicated: unknown space (``track_unknown_space`` false, so 255 never appears), obstacle
heights (a planar laser is always within the height limits), observation persistence (each update
uses exactly the observations passed in, as with ``observation_persistence: 0`` and one map update
per scan).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from loadshare.errors import InputError, ParameterError
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams

FREE_SPACE = 0
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255

_FLT_MAX = float(np.finfo(np.float32).max)
_UINT_MAX = 4294967295
_INF_IS_VALID_EPSILON = np.float32(0.0001)  # [m] laserScanValidInfCallback's epsilon (a float)

IntArray = NDArray[np.int64]


# --------------------------------------------------------------------------------------------------
# cost values
# --------------------------------------------------------------------------------------------------
def _compute_cost(distance_cells: float, resolution_m: float, inscribed_radius_m: float,
                  cost_scaling_factor: float) -> int:
    if distance_cells == 0:
        return LETHAL_OBSTACLE
    if distance_cells * resolution_m <= inscribed_radius_m:
        return INSCRIBED_INFLATED_OBSTACLE
    euclidean_distance = distance_cells * resolution_m
    factor = math.exp(-1.0 * cost_scaling_factor * (euclidean_distance - inscribed_radius_m))
    return int((INSCRIBED_INFLATED_OBSTACLE - 1) * factor)


def cost_table(distance_cells: ArrayLike, resolution_m: float, inscribed_radius_m: float,
               cost_scaling_factor: float) -> NDArray[np.uint8]:
    """Internal cost at a distance from the nearest obstacle [InflationLayer::computeCost].

    Args:
        distance_cells: distances [cells], any shape, >= 0.
        resolution_m: [m/cell].
        inscribed_radius_m: [m] inscribed radius of the padded footprint.
        cost_scaling_factor: [1/m] the inflation layer's exponential weight.

    Returns:
        uint8 array of the same shape: 254 at 0, 253 within the inscribed radius, else
        ⌊252·exp(−w·(d·res − r_inscribed))⌋.
    """
    d = np.asarray(distance_cells, dtype=np.float64)
    costs = [_compute_cost(float(v), resolution_m, inscribed_radius_m, cost_scaling_factor)
             for v in d.ravel()]
    return np.array(costs, dtype=np.uint8).reshape(d.shape)


def _translation_table() -> NDArray[np.int8]:
    table = np.zeros(256, dtype=np.int8)
    i = np.arange(1, 253)
    table[1:253] = 1 + (97 * (i - 1)) // 251
    table[INSCRIBED_INFLATED_OBSTACLE] = 99
    table[LETHAL_OBSTACLE] = 100
    table[NO_INFORMATION] = -1
    return table


def translate_cost(costs: ArrayLike) -> NDArray[np.int8]:
    """Internal 0–255 costs on the published 0–100 scale, −1 unknown [Costmap2DPublisher]."""
    return _translation_table()[np.asarray(costs, dtype=np.uint8)]


# --------------------------------------------------------------------------------------------------
# footprint
# --------------------------------------------------------------------------------------------------
def costmap_footprint(footprint_m: Sequence[Sequence[float]],
                      padding_m: float) -> NDArray[np.float64]:
    """The footprint as costmap_2d uses it: through the parameter string, float32, then padded.

    Args:
        footprint_m: (N, 2) polygon in base_link [m].
        padding_m: [m] ``footprint_padding``.

    Returns:
        (N, 2) [m] padded footprint.
    """
    points = []
    for vertex in footprint_m:
        # writeFootprintToParam prints 6 significant digits, parseVVF reads float32
        x, y = (float(np.float32(float(f"{float(v):.6g}"))) for v in vertex)
        points.append((x + _sign0(x) * padding_m, y + _sign0(y) * padding_m))
    return np.array(points, dtype=np.float64)


def _sign0(v: float) -> float:
    return -1.0 if v < 0.0 else (1.0 if v > 0.0 else 0.0)


def footprint_radii(footprint: NDArray[np.float64]) -> tuple[float, float]:
    """(inscribed, circumscribed) radius [m] [calculateMinAndMaxDistances]."""
    n = len(footprint)
    if n <= 2:
        return float(np.finfo(np.float64).max), 0.0
    lo, hi = float(np.finfo(np.float64).max), 0.0
    for k in range(n):
        x0, y0 = (float(v) for v in footprint[k])
        x1, y1 = (float(v) for v in footprint[(k + 1) % n])
        c, d = x1 - x0, y1 - y0
        t = (-x0 * c - y0 * d) / (c * c + d * d)  # distanceToLine from the robot centre
        xx, yy = (x0, y0) if t < 0 else (x1, y1) if t > 1 else (x0 + t * c, y0 + t * d)
        vertex, edge = math.hypot(x0, y0), math.hypot(xx, yy)
        lo, hi = min(lo, vertex, edge), max(hi, vertex, edge)
    return lo, hi


# --------------------------------------------------------------------------------------------------
# Bresenham (Costmap2D::raytraceLine / bresenham2D), vectorised over rays
# --------------------------------------------------------------------------------------------------
def ray_offsets(dx: ArrayLike, dy: ArrayLike, size_x: int, max_length: int = _UINT_MAX,
                n_steps: int | None = None) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """The cells costmap_2d's ``raytraceLine`` visits along rays, as flat offsets from the start.

    Bresenham's error term starts at ``da/2`` (da, db: major and minor extent) and grows by ``db``
    per major step, so after ``k`` steps the ray has made ``(da/2 + k·db) div da`` minor steps:
    that closed form traces all rays at once. A ray makes ``min((unsigned)(s·da), da)`` steps,
    ``s = min(1, max_length/hypot(dx, dy))``, and visits one cell more (its start).

    Args:
        dx, dy: (n,) end minus start [cells].
        size_x: [cells] row length of the grid (an offset is ``Δj·size_x + Δi``).
        max_length: [cells] costmap_2d's ``max_length`` (the raytrace range).
        n_steps: columns of the result (>= the longest ray's cell count); None: just enough.

    Returns:
        (offsets, counts): (n, n_steps) flat offsets from the start in visiting order, each row
        padded with its last cell; (n,) number of cells each ray visits.
    """
    dx = np.asarray(dx, dtype=np.int64).ravel()
    dy = np.asarray(dy, dtype=np.int64).ravel()
    adx, ady = np.abs(dx), np.abs(dy)
    dist = np.hypot(dx, dy)
    with np.errstate(divide="ignore"):
        scale = np.where(dist == 0.0, 1.0, np.minimum(1.0, float(max_length) / dist))
    x_dominant = adx >= ady
    da = np.where(x_dominant, adx, ady)
    db = np.where(x_dominant, ady, adx)
    end = np.minimum((scale * da).astype(np.int64), da)
    if n_steps is None:
        n_steps = int(end.max()) + 1 if end.size else 1
    # costmap_2d's sign(0) is −1; harmless, a zero extent never takes a minor step
    step_x = np.where(dx > 0, 1, -1)
    step_y = np.where(dy > 0, size_x, -size_x)
    step_a = np.where(x_dominant, step_x, step_y).astype(np.int32)[:, None]
    step_b = np.where(x_dominant, step_y, step_x).astype(np.int32)[:, None]
    k = np.minimum(np.arange(n_steps, dtype=np.int32)[None, :], end.astype(np.int32)[:, None])
    # (da/2 + k·db) div da is exact in float64 for these small integers, and faster than //
    numerator = (da // 2).astype(np.float64)[:, None] + k * db.astype(np.float64)[:, None]
    minor = (numerator / np.maximum(da, 1).astype(np.float64)[:, None]).astype(np.int32)
    return k * step_a + minor * step_b, (end + 1).astype(np.int32)


def line_cells_flat(x0: ArrayLike, y0: ArrayLike, x1: ArrayLike, y1: ArrayLike, size_x: int,
                    max_length: int = _UINT_MAX) -> NDArray[np.int32]:
    """Flat indices ``j·size_x + i`` of the cells ``raytraceLine`` visits, ends included.

    Args:
        x0, y0, x1, y1: cell coordinates, broadcast against each other (one ray per element).
        size_x: [cells] row length of the grid.
        max_length: [cells] costmap_2d's ``max_length``.

    Returns:
        (M,) flat cell indices, ray after ray, each in visiting order.
    """
    coords = np.broadcast_arrays(*(np.asarray(v, dtype=np.int64) for v in (x0, y0, x1, y1)))
    bx0, by0, bx1, by1 = (c.ravel() for c in coords)
    if bx0.size == 0:
        return np.zeros(0, dtype=np.int32)
    offsets, counts = ray_offsets(bx1 - bx0, by1 - by0, size_x, max_length)
    flat = (by0 * size_x + bx0).astype(np.int32)[:, None] + offsets
    return flat[np.arange(offsets.shape[1])[None, :] < counts[:, None]]


# --------------------------------------------------------------------------------------------------
# inflation wavefront (InflationLayer::updateCosts)
# --------------------------------------------------------------------------------------------------
def _canonical_chain_ranks(n: int) -> tuple[IntArray, int]:
    """Rank of the squared-distance sequence along each offset's canonical wavefront chain.

    A cell at offset (a, b), a >= b >= 0, from its obstacle is normally reached from the neighbour
    that shortens the larger coordinate (the one with the smaller distance), so its chain of squared
    distances back to the obstacle is (a²+b², (a−1)²+b², ..., 0). Returns the (n, n) rank table of
    these sequences in lexicographic order and the number of distinct ranks.
    """
    seqs: dict[tuple[int, int], tuple[int, ...]] = {(0, 0): (0,)}
    for a in range(1, n):
        for b in range(a + 1):
            seqs[(a, b)] = (a * a + b * b, *seqs[(a - 1, b) if a - 1 >= b else (b, a - 1)])
    ranks = np.zeros((n, n), dtype=np.int64)
    rank, previous = -1, None
    for key in sorted(seqs, key=seqs.__getitem__):
        if seqs[key] != previous:
            rank, previous = rank + 1, seqs[key]
        ranks[key[0], key[1]] = ranks[key[1], key[0]] = rank
    return ranks, rank + 1


class _Wavefront:
    """costmap_2d's inflation wavefront, solved as a fixpoint instead of run as a queue.

    costmap_2d pops cells by increasing distance to the obstacle ("label") inherited from the
    neighbour whose entry was queued first (4-neighbourhood, one FIFO bin per distance, entries
    below the bin being processed are dropped). Every cell then holds the smallest distance any
    neighbour nearer to its own label can offer, ties going to the neighbour processed first; that
    labelling is unique. Starting from the exact EDT labelling, which is right almost everywhere,
    Jacobi passes over the neighbourhoods of changed cells converge to it in a few passes.

    Processing order between equally distant neighbours (which decides ties between equidistant
    obstacles) is costmap_2d's queue order: by distance, then recursively by the order of the
    neighbour that queued them. It is ranked here by the neighbour's canonical chain
    (:func:`_canonical_chain_ranks`), then obstacle index (obstacles are queued row-major), which is
    that order whenever the chains are canonical; checked against a queue reference in the tests
    (rare misses remain possible when a chain bends around another obstacle's region). Bins are
    keyed by squared distance in cells.
    """

    _BIG = np.int32(2**30)  # squared distance of the padding border

    def __init__(self, size_x: int, size_y: int, cutoff_sq: int,
                 max_table_entries: int = 2**21) -> None:
        self._sx, self._sy, self._w = size_x, size_y, size_x + 2
        self._n_lab = size_x * size_y
        self._cutoff_sq = cutoff_sq  # squared distances >= this cost 0 and never matter
        top = math.isqrt(max(cutoff_sq, 1)) + 1  # larger offsets are beyond the cutoff
        ranks, self._n_ranks = _canonical_chain_ranks(top + 1)
        # tables over cell-to-label offsets (u, v): complete for grids up to ~700 cells a side,
        # clipped to |u|, |v| <= m beyond (a clipped offset is still beyond the cutoff)
        self._clip = (2 * size_x + 1) * (2 * size_y + 1) > max_table_entries
        self._m = m = top + 1 if self._clip else max(size_x, size_y)
        self._side = 2 * m + 1
        self._centre = m * self._side + m
        uu, vv = np.meshgrid(np.arange(-m, m + 1), np.arange(-m, m + 1), indexing="ij")
        self._key = (uu * uu + vv * vv).astype(np.int32).ravel()
        self._invalid = np.int64(self._n_ranks) * cutoff_sq * self._n_lab
        # per neighbour direction (neighbour = cell + (dj, di)): the ordering code of its offer,
        # (key, rank of the neighbour's own offset (u + dj, v + di) from the label), label added
        self._offsets = ((0, 1), (1, 0), (0, -1), (-1, 0))
        self._primary = []
        for dj, di in self._offsets:
            rank = ranks[np.minimum(np.abs(uu + dj), top), np.minimum(np.abs(vv + di), top)].ravel()
            primary = (self._key.astype(np.int64) * self._n_ranks + rank) * self._n_lab
            self._primary.append(np.where(self._key < cutoff_sq, primary, self._invalid))
        jj, ii = np.indices((size_y + 2, size_x + 2))
        self._cj, self._ci = (jj - 1).astype(np.int32), (ii - 1).astype(np.int32)

    def squared_distances(self, seeds: NDArray[np.bool_]) -> NDArray[np.int32]:
        """(size_y, size_x) squared distance [cells²] each cell inflates with (>= cutoff: none)."""
        sx, sy, w = self._sx, self._sy, self._w
        _, (lj, li) = distance_transform_edt(~seeds, return_indices=True)
        inner = (slice(1, -1), slice(1, -1))
        dist = np.full((sy + 2, w), self._BIG, dtype=np.int32)
        lab_j = np.zeros((sy + 2, w), dtype=np.int32)
        lab_i = np.zeros((sy + 2, w), dtype=np.int32)
        lab_j[inner], lab_i[inner] = lj, li
        dist[inner] = (self._cj[inner] - lj) ** 2 + (self._ci[inner] - li) ** 2
        lab = lab_j * sx + lab_i
        active = np.zeros((sy + 2, w), dtype=bool)
        active[inner] = ~seeds & (dist[inner] < self._cutoff_sq)
        # the first pass covers the grid through shifted views, later ones changed neighbourhoods
        grid_best = np.full((sy, sx), self._invalid, dtype=np.int64)
        cj, ci = self._cj[inner], self._ci[inner]
        for (dj, di), primary in zip(self._offsets, self._primary, strict=True):
            view = (slice(1 + dj, sy + 1 + dj), slice(1 + di, sx + 1 + di))
            idx = self._table_index(cj - lab_j[view], ci - lab_i[view])
            valid = self._key.take(idx) > dist[view]
            np.minimum(grid_best, primary.take(idx) + lab[view], out=grid_best, where=valid)
        cells = np.flatnonzero(active[inner])
        cells = self._apply(cells + 2 * (cells // sx) + w + 1, grid_best.ravel()[cells], dist,
                            lab_j, lab_i, lab)
        d_flat, j_flat, i_flat, l_flat = dist.ravel(), lab_j.ravel(), lab_i.ravel(), lab.ravel()
        act = active.ravel()
        touched = np.zeros_like(act)
        for _ in range(4 * (sx + sy)):
            if cells.size == 0:
                return dist[inner]
            touched[:] = False
            for offset in (1, w, -1, -w):
                touched[cells + offset] = True
            cells = np.flatnonzero(touched & act)
            best = np.full(cells.size, self._invalid, dtype=np.int64)
            cj, ci = self._cj.ravel()[cells], self._ci.ravel()[cells]
            for (dj, di), primary in zip(self._offsets, self._primary, strict=True):
                nb = cells + (dj * w + di)
                idx = self._table_index(cj - j_flat[nb], ci - i_flat[nb])
                valid = self._key.take(idx) > d_flat[nb]
                np.minimum(best, primary.take(idx) + l_flat[nb], out=best, where=valid)
            cells = self._apply(cells, best, dist, lab_j, lab_i, lab)
        raise RuntimeError("inflation wavefront did not converge")  # pragma: no cover

    def _table_index(self, u: NDArray[np.int32], v: NDArray[np.int32]) -> NDArray[np.int32]:
        if self._clip:
            np.clip(u, -self._m, self._m, out=u)
            np.clip(v, -self._m, self._m, out=v)
        u *= self._side
        u += v
        u += self._centre
        return u

    def _apply(self, cells: IntArray, best: IntArray, dist: NDArray[np.int32],
               lab_j: NDArray[np.int32], lab_i: NDArray[np.int32],
               lab: NDArray[np.int32]) -> IntArray:
        """Store the evaluated states of ``cells`` (padded flat) that changed; return those cells.

        A cell no neighbour reaches decodes to the cutoff distance, which neither costs nor offers.
        """
        quotient, new_l = np.divmod(best, self._n_lab)
        new_d = quotient // self._n_ranks
        d_flat, l_flat = dist.ravel(), lab.ravel()
        changed = np.flatnonzero((new_d != d_flat[cells]) | (new_l != l_flat[cells]))
        cells, new_d, new_l = cells[changed], new_d[changed], new_l[changed]
        d_flat[cells], l_flat[cells] = new_d, new_l
        lab_j.ravel()[cells], lab_i.ravel()[cells] = np.divmod(new_l, self._sx)
        return cells


# --------------------------------------------------------------------------------------------------
# observations
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Observation:
    """One observation as the obstacle layer buffers it: a point cloud and its sensor origin.

    Attributes:
        points_odom: (N, 2) [m] points in odom, float32 like sensor_msgs/PointCloud2.
        origin_odom: (2,) [m] sensor origin in odom.
        marking: the points mark obstacles (within ``obstacle_range_m``).
        clearing: rays from the origin to the points clear (within ``raytrace_range_m``).
    """

    points_odom: NDArray[np.float32]
    origin_odom: NDArray[np.float64]
    marking: bool = True
    clearing: bool = True

    @staticmethod
    def from_arrays(points_odom: ArrayLike, origin_odom: ArrayLike, *, marking: bool = True,
                    clearing: bool = True, name: str = "points_odom") -> Observation:
        """Validate arrays ((N, 2) points, (2,) origin, [m], odom) and build an Observation."""
        pts = np.asarray(points_odom, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 2)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InputError(f"{name} has shape {pts.shape}: must be (N, 2) [m]")
        if not np.all(np.isfinite(pts)):
            raise InputError(f"{name} contains NaN or Inf: every point must be finite")
        origin = np.asarray(origin_odom, dtype=np.float64).ravel()
        if origin.shape != (2,) or not np.all(np.isfinite(origin)):
            raise InputError(f"sensor origin = {origin.tolist()}: must be 2 finite numbers [m]")
        return Observation(pts.astype(np.float32), origin, marking, clearing)


def _pose(value: ArrayLike, name: str) -> tuple[float, float, float]:
    p = np.asarray(value, dtype=np.float64).ravel()
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"{name} = {p.tolist()}: must be 3 finite numbers (x, y [m], yaw [rad])")
    return float(p[0]), float(p[1]), float(p[2])


def _clip_to_map(wx: NDArray[np.float64], wy: NDArray[np.float64], ox: float, oy: float,
                 bounds: tuple[float, float, float, float]) -> tuple[NDArray[np.float64], ...]:
    """raytraceFreespace's clipping of ray ends, in its order (x-min, y-min, x-max, y-max)."""
    x_lo, y_lo, x_hi, y_hi = bounds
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


def _touch(bounds: list[float], xs: NDArray[np.float64], ys: NDArray[np.float64]) -> None:
    if xs.size:
        bounds[0], bounds[1] = min(bounds[0], float(xs.min())), min(bounds[1], float(ys.min()))
        bounds[2], bounds[3] = max(bounds[2], float(xs.max())), max(bounds[3], float(ys.max()))


# --------------------------------------------------------------------------------------------------
# the costmap
# --------------------------------------------------------------------------------------------------
class Costmap:
    """Rolling-window local costmap with costmap_2d's obstacle and inflation layers (6.1.2).

    Args:
        params: grid, footprint, inflation and range parameters (Table 6.2).

    Several sensors: pass one :class:`Observation` per sensor to :meth:`update` (or several scans
    to :meth:`update_from_scans`); every clearing observation is traced before any marks.
    """

    def __init__(self, params: CostmapParams) -> None:
        self._params = params
        self._res = params.resolution_m
        self._size_x = int(params.width_m / params.resolution_m)
        self._size_y = int(params.height_m / params.resolution_m)
        if self._size_x < 1 or self._size_y < 1:
            raise ParameterError("width_m", (params.width_m, params.height_m),
                                 f"must hold at least one {params.resolution_m} m cell")
        self._origin = np.zeros(2)
        self._layer = np.zeros((self._size_y, self._size_x), dtype=np.uint8)  # obstacle layer
        self._master = np.zeros((self._size_y, self._size_x), dtype=np.uint8)
        self._published: NDArray[np.int8] | None = None
        self._translation = _translation_table()
        self._footprint = costmap_footprint(params.footprint_m, params.footprint_padding_m)
        self._inscribed, self._circumscribed = footprint_radii(self._footprint)
        self._cell_inflation_radius = self._cell_distance(params.inflation_radius_m)
        self._cell_raytrace_range = self._cell_distance(params.raytrace_range_m)
        self._cost_by_sq_distance = self._make_cost_by_sq_distance()
        zero = np.flatnonzero(self._cost_by_sq_distance == 0)
        cutoff = int(zero[0]) if zero.size else self._cost_by_sq_distance.size
        self._wavefront = _Wavefront(self._size_x, self._size_y, cutoff)
        self._need_reinflation = True
        self._last_bounds = (-_FLT_MAX, -_FLT_MAX, _FLT_MAX, _FLT_MAX)
        self._cos_sin_cache: dict[tuple[int, float, float], NDArray[np.float64]] = {}
        self._ray_table: NDArray[np.int32] | None = None  # rays by (Δi, Δj), traced on first use
        self._ray_count: NDArray[np.int32] | None = None
        self._footprint_cache: dict[tuple[tuple[int, ...], tuple[int, ...]], IntArray] = {}

    # ---------------------------------------------------------------------------------- views
    @property
    def costs(self) -> NDArray[np.uint8]:
        """(size_y, size_x) internal master costs 0–255, read-only; ``costs[j, i]``."""
        view = self._master.view()
        view.flags.writeable = False
        return view

    @property
    def published(self) -> NDArray[np.int8]:
        """(size_y, size_x) costs on the published 0–100 scale (the thesis' scale), read-only."""
        if self._published is None:
            self._published = self._translation[self._master]
            self._published.flags.writeable = False
        return self._published

    @property
    def obstacle_layer(self) -> NDArray[np.uint8]:
        """(size_y, size_x) the obstacle layer's own grid (0 free, 254 lethal), read-only."""
        view = self._layer.view()
        view.flags.writeable = False
        return view

    @property
    def origin_m(self) -> NDArray[np.float64]:
        """(2,) [m] odom coordinates of the corner of cell (0, 0)."""
        return self._origin.copy()

    @property
    def published_origin_m(self) -> NDArray[np.float64]:
        """(2,) [m] the OccupancyGrid origin as published: ``mapToWorld(0, 0) − res/2``."""
        return self._origin + 0.5 * self._res - self._res / 2

    @property
    def resolution_m(self) -> float:
        """[m/cell]."""
        return self._res

    @property
    def size_cells(self) -> tuple[int, int]:
        """(size_x, size_y) [cells]; the arrays have shape (size_y, size_x)."""
        return self._size_x, self._size_y

    @property
    def size_m(self) -> tuple[float, float]:
        """[m] costmap_2d's size in meters, (size − 1 + 0.5)·res, used to centre the window."""
        return (self._size_x - 1 + 0.5) * self._res, (self._size_y - 1 + 0.5) * self._res

    @property
    def footprint_m(self) -> NDArray[np.float64]:
        """(N, 2) [m] the padded, float32-parsed footprint in base_link."""
        return self._footprint.copy()

    @property
    def inscribed_radius_m(self) -> float:
        """[m] inscribed radius of the padded footprint (0.4000000060 for the Ridgeback)."""
        return self._inscribed

    @property
    def circumscribed_radius_m(self) -> float:
        """[m] circumscribed radius of the padded footprint (0.6248199696 for the Ridgeback)."""
        return self._circumscribed

    def world_to_cell(self, xy: ArrayLike) -> tuple[int, int] | None:
        """Cell (i, j) holding odom point ``xy`` [m], None off the map [Costmap2D::worldToMap]."""
        wx, wy = (float(v) for v in np.asarray(xy, dtype=np.float64).ravel()[:2])
        if not (wx >= self._origin[0] and wy >= self._origin[1]):
            return None
        i, j = int((wx - self._origin[0]) / self._res), int((wy - self._origin[1]) / self._res)
        return (i, j) if i < self._size_x and j < self._size_y else None

    def cell_center(self, i: int, j: int) -> tuple[float, float]:
        """Odom coordinates [m] of the centre of cell (i, j) [Costmap2D::mapToWorld]."""
        return (float(self._origin[0] + (i + 0.5) * self._res),
                float(self._origin[1] + (j + 0.5) * self._res))

    # ---------------------------------------------------------------------------------- updates
    def update_from_scan(self, scan: ScanInput, pose_laser_odom: ArrayLike,
                         pose_base_odom: ArrayLike) -> None:
        """One update cycle from one LaserScan, a marking and clearing source.

        Args:
            scan: the scan (REP 117 values).
            pose_laser_odom: (3,) [m, m, rad] laser pose (x, y, yaw) in odom.
            pose_base_odom: (3,) [m, m, rad] base_link pose in odom (window centre, footprint).
        """
        self.update_from_scans([(scan, pose_laser_odom)], pose_base_odom)

    def update_from_scans(self, scans: Sequence[tuple[ScanInput, ArrayLike]],
                          pose_base_odom: ArrayLike) -> None:
        """One update cycle from several lasers (e.g. front and rear): all clear, then all mark.

        Args:
            scans: (scan, pose_laser_odom) pairs, each pose (3,) [m, m, rad] in odom.
            pose_base_odom: (3,) [m, m, rad] base_link pose in odom.
        """
        self.update(pose_base_odom, [self.project_scan(scan, pose) for scan, pose in scans])

    def update_from_points(self, pose_base_odom: ArrayLike, hits_odom: ArrayLike,
                           sensor_origin_odom: ArrayLike,
                           clear_endpoints_odom: ArrayLike | None = None) -> None:
        """One update cycle from one point observation.

        Args:
            pose_base_odom: (3,) [m, m, rad] base_link pose in odom.
            hits_odom: (N, 2) [m] returns in odom: they mark (within obstacle range) and, as in
                costmap_2d, are also clearing endpoints.
            sensor_origin_odom: (2,) [m] where the rays start.
            clear_endpoints_odom: (M, 2) [m] clearing-only endpoints (a clearing-only source).
        """
        observations = [Observation.from_arrays(hits_odom, sensor_origin_odom, name="hits_odom")]
        if clear_endpoints_odom is not None:
            observations.append(Observation.from_arrays(clear_endpoints_odom, sensor_origin_odom,
                                                        marking=False, name="clear_endpoints_odom"))
        self.update(pose_base_odom, observations)

    def project_scan(self, scan: ScanInput, pose_laser_odom: ArrayLike) -> Observation:
        """The scan's points in odom as laser_geometry and tf2 produce them (module docstring).

        Args:
            scan: the scan (REP 117 values).
            pose_laser_odom: (3,) [m, m, rad] laser pose in odom.
        """
        lx, ly, lyaw = _pose(pose_laser_odom, "pose_laser_odom")
        ranges = np.asarray(scan.ranges_m, dtype=np.float64).ravel().astype(np.float32)
        r_min, r_max = np.float32(scan.range_min_m), np.float32(scan.range_max_m)
        if self._params.inf_is_valid:
            replacement = np.float32(r_max - _INF_IS_VALID_EPSILON)
            ranges = np.where(np.isposinf(ranges), replacement, ranges)
        cos_sin = self._cos_sin(ranges.size, float(np.float32(scan.angle_min_rad)),
                                float(np.float32(scan.angle_increment_rad)))
        with np.errstate(invalid="ignore"):
            keep = (ranges < r_max) & (ranges >= r_min)
        r = ranges[keep].astype(np.float64)
        x_l = (r * cos_sin[keep, 0]).astype(np.float32)
        y_l = (r * cos_sin[keep, 1]).astype(np.float32)
        # Eigen::Quaternionf::toRotationMatrix of (0, 0, sin(yaw/2), cos(yaw/2)), in float32
        qz, qw = np.float32(math.sin(lyaw / 2.0)), np.float32(math.cos(lyaw / 2.0))
        tz = np.float32(2.0) * qz
        twz, r00 = tz * qw, np.float32(1.0) - tz * qz
        x_o = np.float32(lx) + (r00 * x_l + (-twz) * y_l)
        y_o = np.float32(ly) + (twz * x_l + r00 * y_l)
        return Observation(np.stack([x_o, y_o], axis=1).astype(np.float32), np.array([lx, ly]))

    def _cos_sin(self, n: int, angle_min: float, increment: float) -> NDArray[np.float64]:
        key = (n, angle_min, increment)
        table = self._cos_sin_cache.get(key)
        if table is None:
            angles = [angle_min + float(i) * increment for i in range(n)]
            table = np.array([[math.cos(a), math.sin(a)] for a in angles], dtype=np.float64)
            table = table.reshape(n, 2)
            if len(self._cos_sin_cache) > 8:
                self._cos_sin_cache.clear()
            self._cos_sin_cache[key] = table
        return table

    def update(self, pose_base_odom: ArrayLike, observations: Sequence[Observation]) -> None:
        """One update cycle of the layered costmap [LayeredCostmap::updateMap].

        Args:
            pose_base_odom: (3,) [m, m, rad] base_link pose in odom.
            observations: this cycle's observations; the clearing ones are traced first, then
                the marking ones mark.
        """
        rx, ry, ryaw = _pose(pose_base_odom, "pose_base_odom")
        size_mx, size_my = self.size_m
        self._update_origin(rx - size_mx / 2, ry - size_my / 2)
        bounds = [1e30, 1e30, -1e30, -1e30]
        for obs in observations:
            if obs.clearing:
                self._raytrace_freespace(obs, bounds)
        for obs in observations:
            if obs.marking:
                self._mark(obs, bounds)
        footprint = None
        if self._params.footprint_clearing_enabled:
            c, s = math.cos(ryaw), math.sin(ryaw)
            fx, fy = self._footprint[:, 0], self._footprint[:, 1]
            footprint = np.stack([rx + (fx * c - fy * s), ry + (fx * s + fy * c)], axis=1)
            _touch(bounds, footprint[:, 0], footprint[:, 1])
        bounds = self._inflation_bounds(bounds)
        x0, y0 = self._world_to_map_enforce_bounds(bounds[0], bounds[1])
        xn, yn = self._world_to_map_enforce_bounds(bounds[2], bounds[3])
        x0, y0 = max(0, x0), max(0, y0)
        xn, yn = min(self._size_x, xn + 1), min(self._size_y, yn + 1)
        self._published = None
        if xn < x0 or yn < y0:
            return
        self._master[y0:yn, x0:xn] = FREE_SPACE
        if footprint is not None:
            self._clear_footprint(footprint)
        box = self._master[y0:yn, x0:xn]
        np.maximum(box, self._layer[y0:yn, x0:xn], out=box)
        self._inflate(x0, y0, xn, yn)

    # ------------------------------------------------------------------------------ layer steps
    def _cell_distance(self, world_dist: float) -> int:
        return int(max(0.0, math.ceil(world_dist / self._res)))

    def _update_origin(self, new_ox: float, new_oy: float) -> None:
        cell_ox = int((new_ox - self._origin[0]) / self._res)
        cell_oy = int((new_oy - self._origin[1]) / self._res)
        if cell_ox == 0 and cell_oy == 0:
            return
        self._origin = np.array([self._origin[0] + cell_ox * self._res,
                                 self._origin[1] + cell_oy * self._res])
        sx, sy = self._size_x, self._size_y
        lx, ly = min(max(cell_ox, 0), sx), min(max(cell_oy, 0), sy)
        ux, uy = min(max(cell_ox + sx, 0), sx), min(max(cell_oy + sy, 0), sy)
        for grid in (self._layer, self._master):
            overlap = grid[ly:uy, lx:ux].copy()
            grid[...] = FREE_SPACE
            grid[ly - cell_oy:uy - cell_oy, lx - cell_ox:ux - cell_ox] = overlap

    def _world_to_map(self, wx: NDArray[np.float64], wy: NDArray[np.float64]
                      ) -> tuple[NDArray[np.bool_], IntArray, IntArray]:
        ox, oy = self._origin
        ok = (wx >= ox) & (wy >= oy)
        mx = np.where(ok, (wx - ox) / self._res, 0.0).astype(np.int64)
        my = np.where(ok, (wy - oy) / self._res, 0.0).astype(np.int64)
        ok &= (mx < self._size_x) & (my < self._size_y)
        return ok, mx, my

    def _world_to_map_enforce_bounds(self, wx: float, wy: float) -> tuple[int, int]:
        cells = []
        axes = ((wx, self._origin[0], self._size_x), (wy, self._origin[1], self._size_y))
        for w, origin, size in axes:
            if w < origin:
                cells.append(0)
            elif w >= self._res * size + origin:
                cells.append(size - 1)
            else:
                cells.append(int((w - origin) / self._res))
        return cells[0], cells[1]

    def _raytrace_freespace(self, obs: Observation, bounds: list[float]) -> None:
        ox, oy = float(obs.origin_odom[0]), float(obs.origin_odom[1])
        start = self.world_to_cell((ox, oy))
        if start is None:
            return
        _touch(bounds, np.array([ox]), np.array([oy]))
        if obs.points_odom.shape[0] == 0:
            return
        wx = obs.points_odom[:, 0].astype(np.float64)
        wy = obs.points_odom[:, 1].astype(np.float64)
        x_lo, y_lo = float(self._origin[0]), float(self._origin[1])
        x_hi, y_hi = x_lo + self._size_x * self._res, y_lo + self._size_y * self._res
        out = (wx < x_lo) | (wy < y_lo) | (wx > x_hi) | (wy > y_hi)
        if out.any():
            wx[out], wy[out] = _clip_to_map(wx[out], wy[out], ox, oy, (x_lo, y_lo, x_hi, y_hi))
        ok, x1, y1 = self._world_to_map(wx, wy)
        if not ok.any():
            return
        wx, wy = wx[ok], wy[ok]
        is_end = np.zeros(self._size_x * self._size_y, dtype=bool)
        is_end[y1[ok] * self._size_x + x1[ok]] = True
        ends = np.flatnonzero(is_end)  # rays to the same end cell are the same ray
        base = start[1] * self._size_x + start[0]
        self._layer.reshape(-1)[base + self._rays(ends, start)] = FREE_SPACE
        dx, dy = wx - ox, wy - oy
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.minimum(1.0, self._params.raytrace_range_m / np.hypot(dx, dy))
        scale[np.isnan(scale)] = 1.0  # std::min(1.0, NaN) is 1.0
        _touch(bounds, ox + dx * scale, oy + dy * scale)

    def _rays(self, ends: IntArray, start: tuple[int, int]) -> NDArray[np.int32]:
        """Cached offsets of the rays from ``start`` to the flat cells ``ends``, rows padded."""
        sx, sy = self._size_x, self._size_y
        ray_id = (ends // sx - start[1] + sy - 1) * (2 * sx - 1) + (ends % sx - start[0] + sx - 1)
        if self._ray_table is None or self._ray_count is None:
            n_rays = (2 * sx - 1) * (2 * sy - 1)
            n_steps = min(self._cell_raytrace_range, max(sx, sy)) + 1
            self._ray_table = np.empty((n_rays, n_steps), dtype=np.int32)  # untouched until used
            self._ray_count = np.zeros(n_rays, dtype=np.int32)  # 0: not traced yet
        missing = ray_id[self._ray_count[ray_id] == 0]
        if missing.size:
            dx = missing % (2 * sx - 1) - (sx - 1)
            dy = missing // (2 * sx - 1) - (sy - 1)
            self._ray_table[missing], self._ray_count[missing] = ray_offsets(
                dx, dy, sx, self._cell_raytrace_range, self._ray_table.shape[1])
        return self._ray_table[ray_id, :int(self._ray_count[ray_id].max())]

    def _mark(self, obs: Observation, bounds: list[float]) -> None:
        if obs.points_odom.shape[0] == 0:
            return
        px = obs.points_odom[:, 0].astype(np.float64)
        py = obs.points_odom[:, 1].astype(np.float64)
        ox, oy = float(obs.origin_odom[0]), float(obs.origin_odom[1])
        sq_range = self._params.obstacle_range_m * self._params.obstacle_range_m
        ok, mx, my = self._world_to_map(px, py)
        ok &= (px - ox) * (px - ox) + (py - oy) * (py - oy) < sq_range
        if ok.any():
            self._layer.reshape(-1)[my[ok] * self._size_x + mx[ok]] = LETHAL_OBSTACLE
            _touch(bounds, px[ok], py[ok])

    def _clear_footprint(self, footprint: NDArray[np.float64]) -> None:
        ok, mx, my = self._world_to_map(footprint[:, 0], footprint[:, 1])
        if not ok.all() or len(footprint) < 3:
            return
        base = int(my[0]) * self._size_x + int(mx[0])
        key = (tuple((mx - mx[0]).tolist()), tuple((my - my[0]).tolist()))
        rel = self._footprint_cache.get(key)
        if rel is None:  # the raster depends only on the vertex cells relative to each other
            rel = self._rasterise_footprint(mx, my) - base
            if len(self._footprint_cache) >= 256:
                self._footprint_cache.clear()
            self._footprint_cache[key] = rel
        self._layer.reshape(-1)[base + rel] = FREE_SPACE

    def _rasterise_footprint(self, mx: IntArray, my: IntArray) -> IntArray:
        """Flat cells ``convexFillCells`` sets for the polygon with vertex cells (mx, my).

        convexFillCells sorts the outline cells by x, then for each column fills from the lowest to
        the highest outline cell of that column. (Its walk pairs cells without checking their
        column, which would misbehave for a column holding one outline cell, but a closed outline
        crosses every column twice and holds each extreme vertex twice.)
        """
        nxt = np.roll(np.arange(len(mx)), -1)
        outline = line_cells_flat(mx, my, mx[nxt], my[nxt], self._size_x).astype(np.int64)
        xs, ys = outline % self._size_x, outline // self._size_x
        x_min = int(xs.min())
        n_cols = int(xs.max()) - x_min + 1
        lo = np.full(n_cols, self._size_y, dtype=np.int64)
        hi = np.full(n_cols, -1, dtype=np.int64)
        np.minimum.at(lo, xs - x_min, ys)
        np.maximum.at(hi, xs - x_min, ys)
        rows = np.arange(int(lo.min()), int(hi.max()) + 1)[:, None]
        jj, cc = np.nonzero((rows >= lo[None, :]) & (rows <= hi[None, :]))
        return (jj + int(lo.min())) * self._size_x + cc + x_min

    def _inflation_bounds(self, bounds: list[float]) -> list[float]:
        last, self._last_bounds = self._last_bounds, (bounds[0], bounds[1], bounds[2], bounds[3])
        if self._need_reinflation:
            self._need_reinflation = False
            return [-_FLT_MAX, -_FLT_MAX, _FLT_MAX, _FLT_MAX]
        r = self._params.inflation_radius_m
        return [min(last[0], bounds[0]) - r, min(last[1], bounds[1]) - r,
                max(last[2], bounds[2]) + r, max(last[3], bounds[3]) + r]

    def _make_cost_by_sq_distance(self) -> NDArray[np.uint8]:
        """Cost by squared distance [cells²] to the obstacle; 0 beyond the inflation radius."""
        r = self._cell_inflation_radius
        n_max = (self._size_x - 1) ** 2 + (self._size_y - 1) ** 2
        table = np.zeros(n_max + 1, dtype=np.uint8)
        w = self._params.cost_scaling_factor
        for n in range(min(n_max, r * r) + 1):
            table[n] = _compute_cost(math.sqrt(n), self._res, self._inscribed, w)
            if table[n] == 0:  # costs fall monotonically with distance: the rest stay 0
                break
        return table

    def _inflate(self, x0: int, y0: int, xn: int, yn: int) -> None:
        r = self._cell_inflation_radius
        if r == 0:
            return
        i0, j0 = max(0, x0 - r), max(0, y0 - r)
        i1, j1 = min(self._size_x, xn + r), min(self._size_y, yn + r)
        seeds = np.zeros_like(self._master, dtype=bool)
        seeds[j0:j1, i0:i1] = self._master[j0:j1, i0:i1] == LETHAL_OBSTACLE
        if not seeds.any():
            return
        sq = self._wavefront.squared_distances(seeds)
        np.minimum(sq, self._cost_by_sq_distance.size - 1, out=sq)
        np.maximum(self._master, self._cost_by_sq_distance[sq], out=self._master)
