"""The thesis-mode local costmap: costmap_2d semantics, its compiled kernels, its update thread.

* :mod:`loadshare.costmap.grid`: :class:`Costmap`, the rolling-window grid (docs/spec.md §5.3), the
  cost values and their published translation;
* :mod:`loadshare.costmap._grid_kernels`: the grid's compiled update loops (numba);
* :mod:`loadshare.costmap.updater`: :class:`CostmapUpdater`, the map-update thread that runs each
  scan's update beside the control cycle (``docs/costmap.md``);
* :mod:`loadshare.costmap._updater_kernels`: the thread's compiled loop (numba).
"""

from loadshare.costmap.grid import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap,
    Observation,
    ScanProjection,
    UpdateJob,
    costmap_footprint,
    footprint_radii,
    inflation_cost,
    translate_cost,
)
from loadshare.costmap.updater import CostmapUpdater

__all__ = [
    "FREE_SPACE",
    "INSCRIBED_INFLATED_OBSTACLE",
    "LETHAL_OBSTACLE",
    "NO_INFORMATION",
    "Costmap",
    "CostmapUpdater",
    "Observation",
    "ScanProjection",
    "UpdateJob",
    "costmap_footprint",
    "footprint_radii",
    "inflation_cost",
    "translate_cost",
]
