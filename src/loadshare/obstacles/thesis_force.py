"""The thesis' obstacle force: F_obs = −k_obs ∇U at the robot centre (thesis (6.1), docs/spec.md §5.4).

U is the costmap's **published** 0–100 cost (the thesis' scale, Fig. 6.3), which stays integer.
The thesis does not say how it took the gradient of the grid. This module takes central differences
at the cell centres,

    G_x[j, i] = (U[j, i+1] − U[j, i−1]) / (2·res),   G_y[j, i] = (U[j+1, i] − U[j−1, i]) / (2·res),

and interpolates that gradient field bilinearly between the four cell centres around the robot
centre. Why: it reads only what the grid holds and keeps its integer cost steps (the force at a
cell centre is exactly the central difference there), yet it is continuous in position. A
gradient that is constant over a cell makes the force jump as the base crosses a cell boundary,
and the thesis' very light base (M_base/D_base = 5 ms) then chatters at about ±0.05 m/s where the
pull balances the repulsion, whereas the thesis reports the frontal pull's velocities fading to
zero (ch. 7). The limits this mode exists to reproduce remain: the gradient is that of the
nearest-obstacle cost (costmap_2d combines obstacles by maximum), so on the centre line of a
passage the two walls' slopes meet in a kink and the force reverses within a cell (the narrow
passage oscillation, §8); it is planar and carries no torque (tau_z = 0).

The gradient is taken in odom axes (the grid's) and the force returned in base_link axes. The force
is zero when any cell the stencil needs (the 4 × 4 block of cells around the robot centre) is off
the map, i.e. within 1.5 cells of the window's edge, or has unknown cost (−1; not produced with
``track_unknown_space`` false).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loadshare.arrays import all_finite
from loadshare.costmap import Costmap, translate_cost
from loadshare.errors import InputError, ParameterError
from loadshare.obstacles._thesis_force_kernels import gradient_at


def cost_gradient_odom(costmap: Costmap, xy_odom: ArrayLike) -> NDArray[np.float64] | None:
    """∇U [cost units/m] of the published cost at an odom point (see the module docstring).

    Args:
        costmap: the costmap.
        xy_odom: (2,) [m] point in odom.

    Returns:
        (2,) (∂U/∂x, ∂U/∂y) in odom axes, or None where it is not defined (near or off the
        window's edge, next to an unknown cell).
    """
    x, y = (float(v) for v in np.asarray(xy_odom, dtype=np.float64).ravel()[:2])
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    origin_x, origin_y = costmap.origin_xy_m
    ok, g_x, g_y = gradient_at(costmap.costs, _TRANSLATION, x, y, origin_x, origin_y,
                                costmap.resolution_m)
    return np.array([g_x, g_y]) if ok else None


_TRANSLATION = translate_cost(np.arange(256))  # internal 0–255 → published 0–100, −1 unknown


def thesis_obstacle_force(costmap: Costmap, pose_base_odom: ArrayLike,
                          k_obs: float) -> NDArray[np.float64]:
    """F_obs = −k_obs ∇U at the robot centre, in base_link axes. Implements (6.1).

    Args:
        costmap: the local costmap, updated for this cycle.
        pose_base_odom: (3,) [m, m, rad] base_link pose (x, y, yaw) in odom.
        k_obs: [N per (cost unit/m)] gain (ObstacleParams.k_obs), >= 0.

    Returns:
        (3,) [N, N, N·m] (fx, fy, tau_z) in base_link axes; tau_z is always 0 in thesis mode.
    """
    if isinstance(k_obs, bool) or not isinstance(k_obs, (int, float)) or not math.isfinite(k_obs) \
            or k_obs < 0:
        raise ParameterError("k_obs", k_obs, "must be a finite number >= 0")
    pose = np.asarray(pose_base_odom, dtype=np.float64).ravel()
    if pose.shape != (3,) or not all_finite(pose):
        raise InputError(f"pose_base_odom = {pose.tolist()}: must be 3 finite numbers "
                         "(x, y [m], yaw [rad])")
    gradient = cost_gradient_odom(costmap, pose[:2])
    if gradient is None:
        return np.zeros(3)
    fx_odom, fy_odom = -k_obs * gradient  # (6.1): F_obs = −k_obs ∇U  [N]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([c * fx_odom + s * fy_odom, -s * fx_odom + c * fy_odom, 0.0])
