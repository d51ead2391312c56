"""Compiled (numba) kernel of :mod:`loadshare.obstacles.thesis_force`: the bilinearly interpolated
central-difference gradient of the published cost."""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def gradient_at(costs: NDArray[np.uint8], translation: NDArray[np.int8], x: float, y: float,
                origin_x: float, origin_y: float,
                res: float) -> tuple[bool, float, float]:  # pragma: no cover (compiled)
    """The gradient of :mod:`loadshare.obstacles.thesis_force` at odom (x, y) [m]: (defined, ∂U/∂x, ∂U/∂y).

    Reads the published cost of the 4 × 4 block of cells around the point (rows j0−1 … j0+2,
    columns i0−1 … i0+2) and sums the four weighted central differences in the order (j0, i0),
    (j0, i0+1), (j0+1, i0), (j0+1, i0+1), as integer differences divided by 2·res.
    """
    fx, fy = (x - origin_x) / res - 0.5, (y - origin_y) / res - 0.5  # in cell-centre units
    i0, j0 = math.floor(fx), math.floor(fy)
    size_y, size_x = costs.shape
    if i0 < 1 or j0 < 1 or i0 + 2 > size_x - 1 or j0 + 2 > size_y - 1:
        return False, 0.0, 0.0
    b = np.empty((4, 4), dtype=np.int64)
    for r in range(4):
        for c in range(4):
            v = translation[costs[j0 - 1 + r, i0 - 1 + c]]
            if v < 0:
                return False, 0.0, 0.0
            b[r, c] = v
    tx, ty = fx - i0, fy - j0
    two_res = 2.0 * res
    g_x = 0.0
    g_y = 0.0
    for r in range(2):
        wy = 1.0 - ty if r == 0 else ty
        for c in range(2):
            wx = 1.0 - tx if c == 0 else tx
            w = wy * wx
            g_x += w * ((b[r + 1, c + 2] - b[r + 1, c]) / two_res)
            g_y += w * ((b[r + 2, c + 1] - b[r, c + 1]) / two_res)
    return True, g_x, g_y
