"""Reference: :func:`loadshare.obstacles.human_mask.human_position_odom` as it was before its Python-float
arithmetic (issue 16), numpy throughout. Kept to check it against on seeded random inputs."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from loadshare.io_types import FloatArray


def human_position_odom(pose_odom: ArrayLike, T_base_board_end: ArrayLike | None,
                        offset_m: float = 0.0) -> FloatArray | None:
    """Where the human stands, from the base pose and the ``board_end`` frame (None: not known)."""
    if T_base_board_end is None:
        return None
    pose = np.asarray(pose_odom, dtype=np.float64)
    T = np.asarray(T_base_board_end, dtype=np.float64)
    if pose.shape != (3,) or T.shape != (4, 4) or not (np.all(np.isfinite(pose)) and np.all(np.isfinite(T))):
        return None
    axis = T[:2, 0]
    n = math.hypot(axis[0], axis[1])
    p_base = T[:2, 3] + (offset_m * axis / n if n > 1e-9 else 0.0)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * p_base[0] - s * p_base[1], pose[1] + s * p_base[0] + c * p_base[1]])
