"""Thesis-mode local costmap with ROS costmap_2d semantics, cell for cell (6.1.2, Table 6.2).

One :class:`Costmap` is what the thesis' ``move_base`` local costmap was (docs/spec.md §5.3): a rolling
window, an obstacle layer (LaserScan marking and clearing) and an inflation layer, combined into a
master grid of internal costs 0–255 and published as 0–100. Each behaviour below is replicated from
the ROS 1 noetic sources (ros-planning/navigation ``costmap_2d``, ros-perception ``laser_geometry``,
``tf2_sensor_msgs``); brackets name the C++ function. The per-scan steps (projection, clearing,
marking, footprint clearing, window shift, update bounds) and the inflation queue run compiled
(numba, ``error_model="numpy"`` for IEEE division by zero), point by point with the same float32
and float64 operations in the same order as the formulas below; numba does not contract them to
FMA. tests/test_costmap_grid_kernels.py checks them bit for bit against a numpy implementation. An
update is split in two: :meth:`Costmap.prepare_update` (Python: checks, the window's new origin, the
observations packed into arrays) and :meth:`Costmap.apply_update` (one compiled call,
:func:`loadshare.costmap._grid_kernels.update_map`, that touches the grids), so that the map-update
thread of :mod:`loadshare.costmap.updater` can run the second half without the GIL. When the
controller reads the map (one control cycle after the scan, by default) is that module's business.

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
  clearing (:func:`loadshare.costmap._grid_kernels.clear_rays`) runs costmap_2d's loop once per
  distinct end cell; it visits the cells of the closed form that the tests' reference
  (``tests/reference/costmap_reference.py`` ``ray_offsets``) traces many rays at once with.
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
  entry for entry by :func:`loadshare.costmap._grid_kernels.inflation_queue` (compiled with numba), so the result equals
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
  EDT makes them, contrary to docs/spec.md §5.3's remark. Bins from the first zero cost on are not run: they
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
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.costmap._grid_kernels import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    project_points,
    update_map,
)
from loadshare.errors import InputError, ParameterError
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams

_FLT_MAX = float(np.finfo(np.float32).max)
_INF_IS_VALID_EPSILON = np.float32(0.0001)  # [m] laserScanValidInfCallback's epsilon (a float)


# --------------------------------------------------------------------------------------------------
# cost values
# --------------------------------------------------------------------------------------------------
def inflation_cost(distance_cells: float, resolution_m: float, inscribed_radius_m: float,
                   cost_scaling_factor: float) -> int:
    """Internal cost at ``distance_cells`` from the nearest obstacle [InflationLayer::computeCost]:
    254 at 0, 253 within the inscribed radius, else ⌊252·exp(−w·(d·res − r_inscribed))⌋."""
    if distance_cells == 0:
        return LETHAL_OBSTACLE
    if distance_cells * resolution_m <= inscribed_radius_m:
        return INSCRIBED_INFLATED_OBSTACLE
    euclidean_distance = distance_cells * resolution_m
    factor = math.exp(-1.0 * cost_scaling_factor * (euclidean_distance - inscribed_radius_m))
    return int((INSCRIBED_INFLATED_OBSTACLE - 1) * factor)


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
# observations
# --------------------------------------------------------------------------------------------------
class UpdateJob(NamedTuple):
    """A prepared update (:meth:`Costmap.prepare_update`), the arguments of
    :func:`loadshare.costmap._grid_kernels.update_map` that change from update to update."""

    points: NDArray[np.float64]  # (N, 2) [m] every observation's points, odom
    observations: NDArray[np.float64]  # (n, 6) rows of points, sensor origin, clearing, marking
    job_f: NDArray[np.float64]  # (6,) new origin [m], robot position [m], cos and sin of yaw
    job_i: NDArray[np.int64]  # (4,) origin shift [cells], reinflate, number of observations


class ScanProjection(NamedTuple):
    """A scan ready for :func:`loadshare.costmap._grid_kernels.project_points` (:meth:`Costmap.scan_projection`)."""

    ranges: NDArray[np.float32]  # (n,) the ranges as float32 (as sensor_msgs holds them)
    cos_sin: NDArray[np.float64]  # (n, 2) cos and sin of each beam's angle
    key: tuple[int, float, float]  # (n, angle_min, angle_increment) of that table
    # (range_min, range_max, inf_is_valid, +Inf replacement, laser x, y, r00, r10): the kernel's
    # trailing arguments, float32 but the flag
    args: tuple[np.float32, np.float32, bool, np.float32, np.float32, np.float32, np.float32,
                np.float32]
    origin_odom: NDArray[np.float64]  # (2,) [m] the laser position in odom (rays start there)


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
    if p.shape == (3,):
        x, y, yaw = float(p[0]), float(p[1]), float(p[2])
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw):
            return x, y, yaw
    raise InputError(f"{name} = {p.tolist()}: must be 3 finite numbers (x, y [m], yaw [rad])")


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

    # the update state that clear() sets
    _origin_xy: tuple[float, float]
    _published: NDArray[np.int8] | None
    _need_reinflation: bool

    def __init__(self, params: CostmapParams) -> None:
        self._params = params
        self._res = params.resolution_m
        self._size_x = int(params.width_m / params.resolution_m)
        self._size_y = int(params.height_m / params.resolution_m)
        if self._size_x < 1 or self._size_y < 1:
            raise ParameterError("width_m", (params.width_m, params.height_m),
                                 f"must hold at least one {params.resolution_m} m cell")
        self._layer = np.zeros((self._size_y, self._size_x), dtype=np.uint8)  # obstacle layer
        self._master = np.zeros((self._size_y, self._size_x), dtype=np.uint8)
        self._last_bounds = np.zeros(4)  # [m] the last update's obstacle bounds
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
        self._half_size_m = (self.size_m[0] / 2, self.size_m[1] / 2)
        self._sq_obstacle_range = params.obstacle_range_m * params.obstacle_range_m
        self._cos_sin_cache: dict[tuple[int, float, float], NDArray[np.float64]] = {}
        self._ray_seen = np.zeros(self._size_x * self._size_y, dtype=np.bool_)  # clear_rays scratch
        self.clear()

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

    def published_block(self, i0: int, j0: int, width: int, height: int) -> NDArray[np.int8]:
        """``published[j0:j0+height, i0:i0+width]``, translating only those cells (per-step reads)."""
        return self._translation[self._master[j0:j0 + height, i0:i0 + width]]

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        """[m] odom coordinates of the corner of cell (0, 0), as floats (see :attr:`origin_m`)."""
        return self._origin_xy

    @property
    def obstacle_layer(self) -> NDArray[np.uint8]:
        """(size_y, size_x) the obstacle layer's own grid (0 free, 254 lethal), read-only."""
        view = self._layer.view()
        view.flags.writeable = False
        return view

    @property
    def origin_m(self) -> NDArray[np.float64]:
        """(2,) [m] odom coordinates of the corner of cell (0, 0)."""
        return np.array(self._origin_xy)

    @property
    def published_origin_m(self) -> NDArray[np.float64]:
        """(2,) [m] the OccupancyGrid origin as published: ``mapToWorld(0, 0) − res/2``."""
        return np.array(self._origin_xy) + 0.5 * self._res - self._res / 2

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
        ox, oy = self._origin_xy
        if not (wx >= ox and wy >= oy):
            return None
        i, j = int((wx - ox) / self._res), int((wy - oy) / self._res)
        return (i, j) if i < self._size_x and j < self._size_y else None

    def cell_center(self, i: int, j: int) -> tuple[float, float]:
        """Odom coordinates [m] of the centre of cell (i, j) [Costmap2D::mapToWorld]."""
        ox, oy = self._origin_xy
        return float(ox + (i + 0.5) * self._res), float(oy + (j + 0.5) * self._res)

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
            pose_laser_odom: (3,) [m] laser pose in odom.
        """
        sp = self.scan_projection(scan, pose_laser_odom)
        return Observation(project_points(sp.ranges, sp.cos_sin, *sp.args), sp.origin_odom)

    def scan_projection(self, scan: ScanInput, pose_laser_odom: ArrayLike) -> ScanProjection:
        """What :func:`~loadshare.costmap._grid_kernels.project_points` needs to project the scan.

        Raises:
            InputError: the laser pose is not 3 finite numbers.
        """
        lx, ly, lyaw = _pose(pose_laser_odom, "pose_laser_odom")
        ranges = np.asarray(scan.ranges_m, dtype=np.float64).ravel().astype(np.float32)
        r_min, r_max = np.float32(scan.range_min_m), np.float32(scan.range_max_m)
        key = (ranges.size, float(np.float32(scan.angle_min_rad)),
               float(np.float32(scan.angle_increment_rad)))
        # Eigen::Quaternionf::toRotationMatrix of (0, 0, sin(yaw/2), cos(yaw/2)), in float32
        qz, qw = np.float32(math.sin(lyaw / 2.0)), np.float32(math.cos(lyaw / 2.0))
        tz = np.float32(2.0) * qz
        args = (r_min, r_max, self._params.inf_is_valid, np.float32(r_max - _INF_IS_VALID_EPSILON),
                np.float32(lx), np.float32(ly), np.float32(1.0) - tz * qz, tz * qw)
        return ScanProjection(ranges, self._cos_sin(*key), key, args, np.array([lx, ly]))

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
        self.apply_update(self.prepare_update(pose_base_odom, observations))

    def prepare_update(self, pose_base_odom: ArrayLike,
                       observations: Sequence[Observation]) -> UpdateJob:
        """The Python half of :meth:`update`: check the pose, move the window's origin, pack the
        observations. The grids are not touched until :meth:`apply_update` runs the job (until
        then the origin is already the new one: read nothing in between).

        Raises:
            InputError: the pose is not 3 finite numbers.
        """
        rx, ry, ryaw = _pose(pose_base_odom, "pose_base_odom")
        cell_ox, cell_oy = self._move_origin(rx - self._half_size_m[0], ry - self._half_size_m[1])
        reinflate, self._need_reinflation = self._need_reinflation, False
        n = len(observations)
        table = np.zeros((n, 6))
        parts = []
        start = 0
        for k, obs in enumerate(observations):
            m = obs.points_odom.shape[0]
            table[k] = (start, start + m, float(obs.origin_odom[0]), float(obs.origin_odom[1]),
                        1.0 if obs.clearing else 0.0, 1.0 if obs.marking else 0.0)
            parts.append(obs.points_odom)
            start += m
        # float32 points held in double: exact, and what the kernels compute with
        points = (np.concatenate(parts).astype(np.float64, copy=False) if n
                  else np.zeros((0, 2)))
        ox, oy = self._origin_xy
        return UpdateJob(
            points=points.reshape(-1, 2),
            observations=table,
            job_f=np.array([ox, oy, rx, ry, math.cos(ryaw), math.sin(ryaw)]),
            job_i=np.array([cell_ox, cell_oy, 1 if reinflate else 0, n], dtype=np.int64),
        )

    def apply_update(self, job: UpdateJob) -> None:
        """Run a prepared update on the grids (:func:`loadshare.costmap._grid_kernels.update_map`)."""
        update_map(self._layer, self._master, self._last_bounds, self._ray_seen,
                   self._footprint, self._queue_costs, job.points, job.observations, job.job_f,
                   job.job_i, *self.kernel_constants)
        self._published = None

    @property
    def kernel_constants(self) -> tuple[float, float, int, float, bool, float, int]:
        """The constant trailing arguments of :func:`~loadshare.costmap._grid_kernels.update_map`."""
        p = self._params
        return (self._res, p.raytrace_range_m, self._cell_raytrace_range,
                self._sq_obstacle_range, p.footprint_clearing_enabled, p.inflation_radius_m,
                self._cell_inflation_radius)

    def kernel_arrays(self) -> tuple[NDArray[np.generic], ...]:
        """The grids and scratch :func:`~loadshare.costmap._grid_kernels.update_map` works on in place
        (layer, master, last bounds, ray scratch, footprint, inflation costs): always these
        same arrays, for the life of the costmap."""
        return (self._layer, self._master, self._last_bounds, self._ray_seen, self._footprint,
                self._queue_costs)

    def clear(self) -> None:
        """Back to the state of a new costmap, in place (the arrays stay the same objects)."""
        self._origin_xy = (0.0, 0.0)  # [m] odom corner of cell (0, 0)
        self._layer.fill(FREE_SPACE)
        self._master.fill(FREE_SPACE)
        self._published = None
        self._need_reinflation = True
        self._last_bounds[:] = (-_FLT_MAX, -_FLT_MAX, _FLT_MAX, _FLT_MAX)

    def copy_state_from(self, other: Costmap) -> None:
        """Take another costmap's state (same parameters): grids, origin, update bookkeeping."""
        np.copyto(self._layer, other._layer)
        np.copyto(self._master, other._master)
        np.copyto(self._last_bounds, other._last_bounds)
        self._origin_xy = other._origin_xy
        self._need_reinflation = other._need_reinflation
        self._published = None

    # ------------------------------------------------------------------------------ layer steps
    def _cell_distance(self, world_dist: float) -> int:
        return int(max(0.0, math.ceil(world_dist / self._res)))

    def _move_origin(self, new_ox: float, new_oy: float) -> tuple[int, int]:
        """The origin moves in whole cells, truncating toward zero [updateOrigin]; the shift."""
        ox, oy = self._origin_xy
        cell_ox = int((new_ox - ox) / self._res)
        cell_oy = int((new_oy - oy) / self._res)
        if cell_ox != 0 or cell_oy != 0:
            self._origin_xy = (ox + cell_ox * self._res, oy + cell_oy * self._res)
        return cell_ox, cell_oy

    def _make_cost_by_sq_distance(self) -> NDArray[np.uint8]:
        """Cost by squared distance [cells²] to the obstacle; 0 beyond the inflation radius."""
        r = self._cell_inflation_radius
        n_max = (self._size_x - 1) ** 2 + (self._size_y - 1) ** 2
        table = np.zeros(n_max + 1, dtype=np.uint8)
        w = self._params.cost_scaling_factor
        for n in range(min(n_max, r * r) + 1):
            table[n] = inflation_cost(math.sqrt(n), self._res, self._inscribed, w)
            if table[n] == 0:  # costs fall monotonically with distance: the rest stay 0
                break
        return table
