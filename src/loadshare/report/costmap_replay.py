"""The controller's local costmap at any time of a run, rebuilt by replaying the recorded scans.

The recording keeps every LaserScan the controller received (``scan_ranges_m``, ``scan_t_s``) with
the odometry pose it was given (``scan_pose_odom``). Feeding them in order to a fresh
:class:`loadshare.costmap.Costmap` with the run's costmap parameters rebuilds the grid the
controller held (costmap_2d's rolling window depends on history, so the replay starts at the first
scan). The laser pose is the odometry pose carried by the laser's mount in ``base_link``, taken
from the URDF as the controller does (:meth:`RunData.laser_mount`).

When a run has no scans (``record_scans=False``) the costmap is built from the obstacle outlines
instead: each update marks points 1 cm apart on the outlines within the marking range, seen from
the base centre (the ground truth the LIDAR would see, without occlusion). :attr:`source` says
which one a snapshot came from.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from loadshare.costmap import Costmap
from loadshare.io_types import FloatArray, ScanInput
from loadshare.params import CostmapParams, from_dict
from loadshare.report.rundata import RunData

SOURCE_SCANS = "scans"
SOURCE_GEOMETRY = "geometry"


@dataclass(frozen=True)
class CostmapSnapshot:
    """The costmap at one time.

    Attributes:
        t_s: time of the last update included [s].
        grid: (size_y, size_x) published costs 0–100 (costmap_2d scale, thesis Fig. 7.7),
            indexed ``grid[j, i]``.
        origin_m: (2,) odom coordinates of the corner of cell (0, 0) [m].
        resolution_m: cell size [m].
        source: ``scans`` (replayed LIDAR) or ``geometry`` (obstacle outlines).
    """

    t_s: float
    grid: NDArray[np.int8]
    origin_m: FloatArray
    resolution_m: float
    source: str

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid in odom [m] (matplotlib ``imshow`` extent)."""
        ny, nx = self.grid.shape
        x0, y0 = float(self.origin_m[0]), float(self.origin_m[1])
        return x0, x0 + nx * self.resolution_m, y0, y0 + ny * self.resolution_m

    def cost_at(self, xy_m: Sequence[float]) -> int:
        """Published cost of the cell holding odom point ``xy_m``; -1 off the map."""
        i = int(np.floor((xy_m[0] - self.origin_m[0]) / self.resolution_m))
        j = int(np.floor((xy_m[1] - self.origin_m[1]) / self.resolution_m))
        ny, nx = self.grid.shape
        return int(self.grid[j, i]) if 0 <= i < nx and 0 <= j < ny else -1


def costmap_params(run: RunData) -> CostmapParams:
    """The costmap parameters the run's controller used (defaults when the metadata has none)."""
    return from_dict(CostmapParams, run.meta.get("params", {}).get("costmap", {}), "costmap")


class CostmapReplay:
    """Replays a run's costmap forward in time; ask for snapshots at non-decreasing times."""

    def __init__(self, run: RunData, geometry_rate_hz: float = 10.0) -> None:
        self.run = run
        self.params = costmap_params(run)
        self.costmap = Costmap(self.params)
        scan_meta = dict(run.meta.get("scan", {}))
        xyz, self._laser_yaw = run.laser_mount()
        self._laser_xy = xyz[:2]
        self._scan_geometry = scan_meta
        self._use_scans = (
            "scan_ranges_m" in run
            and len(run["scan_t_s"]) > 0
            and "scan_pose_odom" in run
            and {"angle_min_rad", "angle_increment_rad", "range_min_m", "range_max_m"}
            <= scan_meta.keys()
        )
        self.source = SOURCE_SCANS if self._use_scans else SOURCE_GEOMETRY
        if self._use_scans:
            self._update_t = np.asarray(run["scan_t_s"], dtype=np.float64)
        else:
            t = run.t_s
            n = max(1, round((t[-1] - t[0]) * geometry_rate_hz) + 1) if len(t) else 0
            self._update_t = np.linspace(t[0], t[-1], n) if n else np.zeros(0)
        self._next = 0
        self._t_last = -np.inf

    def _apply(self, u: int) -> None:
        run = self.run
        if self._use_scans:
            pose = np.asarray(run["scan_pose_odom"][u], dtype=np.float64)
            c, s = np.cos(pose[2]), np.sin(pose[2])
            laser = pose[:2] + np.array([[c, -s], [s, c]]) @ self._laser_xy
            g = self._scan_geometry
            scan = ScanInput(
                ranges_m=np.asarray(run["scan_ranges_m"][u], dtype=np.float64),
                angle_min_rad=float(g["angle_min_rad"]),
                angle_increment_rad=float(g["angle_increment_rad"]),
                range_min_m=float(g["range_min_m"]),
                range_max_m=float(g["range_max_m"]),
                stamp_s=float(self._update_t[u]),
            )
            pose_laser = np.array([laser[0], laser[1], pose[2] + self._laser_yaw])
            self.costmap.update_from_scan(scan, pose_laser, pose)
            return
        k = int(np.clip(np.searchsorted(run.t_s, self._update_t[u]), 0, len(run.t_s) - 1))
        pose = np.asarray(run["base_pose_odom"][k], dtype=np.float64)
        points = [densify(o, 0.01) for o in run.obstacle_outlines_m(k)]
        hits = np.concatenate(points) if points else np.zeros((0, 2))
        hits = (
            hits[np.hypot(*(hits - pose[:2]).T) < self.params.obstacle_range_m]
            if len(hits)
            else hits
        )
        self.costmap.update_from_points(pose, hits, pose[:2])

    def at(self, t_s: float) -> CostmapSnapshot:
        """The costmap after every update stamped at or before ``t_s``.

        Raises:
            ValueError: ``t_s`` is earlier than a time asked for before (the replay only goes
                forward).
        """
        if t_s < self._t_last:
            raise ValueError(
                f"t_s = {t_s}: the replay only goes forward (last asked {self._t_last})"
            )
        self._t_last = t_s
        while self._next < len(self._update_t) and self._update_t[self._next] <= t_s + 1e-9:
            self._apply(self._next)
            self._next += 1
        t_update = float(self._update_t[self._next - 1]) if self._next else float("nan")
        return CostmapSnapshot(
            t_s=t_update,
            grid=np.array(self.costmap.published),
            origin_m=self.costmap.origin_m,
            resolution_m=self.costmap.resolution_m,
            source=self.source,
        )

    def snapshots(self, times_s: Sequence[float]) -> Iterator[CostmapSnapshot]:
        """Snapshots at each of the non-decreasing ``times_s``."""
        for t in times_s:
            yield self.at(float(t))


def densify(outline_m: FloatArray, spacing_m: float) -> FloatArray:
    """Points along a closed polygon at most ``spacing_m`` apart (vertices included), (n, 2) [m]."""
    closed = np.vstack([outline_m, outline_m[:1]])
    out = []
    for a, b in itertools.pairwise(closed):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
        out.append(a + (b - a) * (np.arange(n)[:, None] / n))
    return np.concatenate(out)


def costmap_at_closest_approach(run: RunData) -> CostmapSnapshot:
    """The costmap at the row of smallest clearance (thesis Fig. 7.7)."""
    k = run.closest_approach_index()
    return CostmapReplay(run).at(float(run.t_s[k]))


__all__ = [
    "CostmapReplay",
    "CostmapSnapshot",
    "costmap_at_closest_approach",
    "costmap_params",
    "densify",
]
