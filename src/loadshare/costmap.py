"""Thesis-mode local costmap with ROS costmap_2d semantics, cell for cell (6.1.2, Table 6.2).

One :class:`Costmap` is what the thesis' ``move_base`` local costmap was (SPEC §5.3): a rolling
window, an obstacle layer (LaserScan marking and clearing) and an inflation layer, combined into a
master grid of internal costs 0–255 and published as 0–100. Each behaviour below is replicated from
the ROS 1 noetic sources (ros-planning/navigation ``costmap_2d``, ros-perception ``laser_geometry``,
``tf2_sensor_msgs``), vectorised with numpy except the inflation queue (numba); brackets name the C++
function.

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
  ``ceil(raytrace_range/res)`` cells [Costmap2D::raytraceLine, bresenham2D, cellDistance]. The
  clearing runs compiled (:func:`_clear_rays`, once per distinct end cell) with the same closed
  form as :func:`ray_offsets`, which traces many rays at once in numpy for the footprint outline.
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
* Inflation [InflationLayer::updateCosts, enqueue, computeCost]: costmap_2d's queue itself, run
  entry for entry by :func:`_inflation_queue` (compiled with numba), so the result equals
  costmap_2d's on every update, ties included. Seeds are the master's LETHAL cells in the box grown
  by ``ceil(inflation_radius/res)`` cells, queued row-major in bin 0; bins (FIFO lists keyed by the
  distance to the entry's obstacle, here its exact integer square) are run in increasing order; a
  popped cell not yet seen takes the obstacle of that entry, is written ``max(old, cost)`` and
  queues its neighbours −x, −y, +x, +y with that obstacle (dropped if seen, farther than the
  radius, or below the current bin). The cost comes from the distance ``d`` [cells] to *that*
  obstacle: 254 at 0, 253 while ``d·res ≤ r_inscribed``, else
  ``(uint8)(252·exp(−w·(d·res − r_inscribed)))``: nearest obstacle, never summed. The obstacle a
  cell inherits is usually its nearest one, but not always: with noisy or cluttered scans a good
  share of updates (3–40 % in the tests' scenes) has a few cells a few units cheaper than an exact
  EDT makes them, contrary to SPEC §5.3's remark. Bins from the first zero cost on are not run: they
  could only write ``max(old, 0)``.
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

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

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


@numba.njit(cache=True, nogil=True)
def _clear_rays(layer: NDArray[np.uint8], start: int, ends: NDArray[np.int64], size_x: int,
                max_length: int, seen: NDArray[np.bool_]) -> None:  # pragma: no cover (compiled)
    """Set FREE every cell ``raytraceLine`` visits from flat cell ``start`` to each of ``ends``.

    The same closed form as :func:`ray_offsets` (Bresenham with the error term starting at da/2),
    one ray per distinct end cell (rays to the same cell are the same ray).

    Args:
        layer: (size_y, size_x) C-contiguous obstacle layer, updated in place.
        start: flat index of the ray origin's cell.
        ends: flat indices of the end cells (duplicates allowed).
        size_x: [cells] row length.
        max_length: [cells] costmap_2d's ``max_length``.
        seen: (size_x·size_y,) scratch, all False on entry and on return.
    """
    flat = layer.ravel()
    x0, y0 = start % size_x, start // size_x
    for e in range(ends.size):
        end_cell = ends[e]
        if seen[end_cell]:
            continue
        seen[end_cell] = True
        dx, dy = end_cell % size_x - x0, end_cell // size_x - y0
        adx, ady = abs(dx), abs(dy)
        dist = math.hypot(dx, dy)
        scale = 1.0 if dist == 0.0 else min(1.0, max_length / dist)
        step_x = 1 if dx > 0 else -1
        step_y = size_x if dy > 0 else -size_x
        if adx >= ady:
            da, db, step_a, step_b = adx, ady, step_x, step_y
        else:
            da, db, step_a, step_b = ady, adx, step_y, step_x
        n = min(int(scale * da), da)
        half, denom = da // 2, max(da, 1)
        for k in range(n + 1):
            flat[start + k * step_a + ((half + k * db) // denom) * step_b] = 0
    for e in range(ends.size):
        seen[ends[e]] = False


# --------------------------------------------------------------------------------------------------
# inflation queue (InflationLayer::updateCosts)
# --------------------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _inflation_queue(master: NDArray[np.uint8], i0: int, j0: int, i1: int, j1: int,
                     cost_by_sq: NDArray[np.uint8]) -> None:  # pragma: no cover (compiled)
    """costmap_2d's inflation queue, entry for entry, writing ``max(old, cost)`` into ``master``.

    Seeds are the LETHAL cells of ``master[j0:j1, i0:i1]`` in row-major order, all in bin 0. Bins
    are keyed by the squared distance [cells²] to an entry's obstacle (costmap_2d's double key
    ``hypot(Δi, Δj)`` orders them the same way); each bin is a FIFO list, processed in key order.
    A popped entry whose cell is already seen is skipped; otherwise the cell is marked seen,
    inflated with the cost of its entry's distance and its 4 neighbours (−x, −y, +x, +y) are
    queued with the same obstacle unless seen, beyond the last bin or below the current bin (a
    key below the map's iterator is never visited). Bins from the first zero cost on are not run:
    their entries could only write ``max(old, 0)``.

    Args:
        master: (size_y, size_x) C-contiguous master grid, updated in place.
        i0, j0, i1, j1: seed box [cells], half-open.
        cost_by_sq: cost by squared distance for every bin that is run (len = last key + 1).
    """
    sy, sx = master.shape
    n = sx * sy
    flat = master.ravel()
    n_bins = cost_by_sq.size
    seen = np.zeros(n, dtype=np.bool_)
    cap = 5 * n  # seeds, plus at most 4 entries queued by each cell processed
    entry_cell = np.empty(cap, dtype=np.int32)
    entry_src = np.empty(cap, dtype=np.int32)
    entry_next = np.empty(cap, dtype=np.int32)
    head = np.full(n_bins, -1, dtype=np.int32)
    tail = np.full(n_bins, -1, dtype=np.int32)
    count = 0
    for j in range(j0, j1):
        for i in range(i0, i1):
            k = j * sx + i
            if flat[k] == 254:
                entry_cell[count], entry_src[count], entry_next[count] = k, k, -1
                if tail[0] < 0:
                    head[0] = count
                else:
                    entry_next[tail[0]] = count
                tail[0] = count
                count += 1
    for current in range(n_bins):
        e = head[current]
        while e >= 0:
            k, s = entry_cell[e], entry_src[e]
            if not seen[k]:
                seen[k] = True
                mx, my, ox, oy = k % sx, k // sx, s % sx, s // sx
                cost = cost_by_sq[(mx - ox) * (mx - ox) + (my - oy) * (my - oy)]
                if cost > flat[k]:
                    flat[k] = cost
                for q in range(4):
                    nx, ny = mx, my
                    if q == 0:
                        nx -= 1
                    elif q == 1:
                        ny -= 1
                    elif q == 2:
                        nx += 1
                    else:
                        ny += 1
                    if nx < 0 or ny < 0 or nx >= sx or ny >= sy:
                        continue
                    nk = ny * sx + nx
                    if seen[nk]:
                        continue
                    d = (nx - ox) * (nx - ox) + (ny - oy) * (ny - oy)
                    if d >= n_bins or d < current:
                        continue
                    entry_cell[count], entry_src[count], entry_next[count] = nk, s, -1
                    if tail[d] < 0:
                        head[d] = count
                    else:
                        entry_next[tail[d]] = count
                    tail[d] = count
                    count += 1
            e = entry_next[e]  # read after queueing: an entry of the current bin is appended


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
        # bins from the first zero cost on are not run (they could only write max(old, 0)); the
        # table ends at r² at the latest, the last bin costmap_2d queues (distance <= radius)
        zero = np.flatnonzero(self._cost_by_sq_distance == 0)
        n_bins = int(zero[0]) if zero.size else self._cost_by_sq_distance.size
        self._queue_costs = np.ascontiguousarray(self._cost_by_sq_distance[:n_bins])
        self._need_reinflation = True
        self._last_bounds = (-_FLT_MAX, -_FLT_MAX, _FLT_MAX, _FLT_MAX)
        self._cos_sin_cache: dict[tuple[int, float, float], NDArray[np.float64]] = {}
        self._ray_seen = np.zeros(self._size_x * self._size_y, dtype=np.bool_)  # _clear_rays scratch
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
        _clear_rays(self._layer, start[1] * self._size_x + start[0],
                    y1[ok] * self._size_x + x1[ok], self._size_x, self._cell_raytrace_range,
                    self._ray_seen)
        dx, dy = wx - ox, wy - oy
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.minimum(1.0, self._params.raytrace_range_m / np.hypot(dx, dy))
        scale[np.isnan(scale)] = 1.0  # std::min(1.0, NaN) is 1.0
        _touch(bounds, ox + dx * scale, oy + dy * scale)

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
        if r == 0 or self._queue_costs.size == 0:
            return
        i0, j0 = max(0, x0 - r), max(0, y0 - r)
        i1, j1 = min(self._size_x, xn + r), min(self._size_y, yn + r)
        _inflation_queue(self._master, i0, j0, i1, j1, self._queue_costs)
