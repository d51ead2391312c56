"""Compiled (numba) control step of :class:`loadshare.obstacles.field_model.FieldObstacleModel`.

The field's step (:func:`loadshare.obstacles._field_kernels.field_step`) and the direction
proposal's (:func:`loadshare.obstacles._direction_kernels.proposal_step_at`) in one call, their
wrenches summed as the Python step sums them: the same floats as ``ObstacleField.query_checked``
and ``DirectionProposal.update_checked`` called one after the other
(``tests/test_field_model_step.py`` compares the two to the bit).
"""

from __future__ import annotations

import numba
import numpy as np

from loadshare.io_types import FloatArray
from loadshare.obstacles._direction_kernels import G_ENABLED, S_BLOCKED, proposal_step_at
from loadshare.obstacles._field_kernels import field_step


@numba.njit(cache=True, nogil=True, error_model="numpy")
def model_step(base_pts: FloatArray, base_extra: FloatArray, board_pts: FloatArray,
               board_extra: FloatArray, field_consts: FloatArray, filt: FloatArray,
               state: FloatArray, law: FloatArray, geometry: FloatArray, pts: FloatArray,
               corners: FloatArray, board_local: FloatArray, x: float, y: float, yaw: float,
               has_board: bool, bx: float, by: float, byaw: float, w0: float, w1: float,
               dt_s: float) -> tuple[FloatArray, bool, float]:  # pragma: no cover (compiled)
    """One control step of the field model on checked inputs: (F_obs (3,) in ``base_link`` axes,
    blocked, clearance [m]); the field's filter and the proposal's state advance.

    Args:
        base_pts, base_extra, board_pts, board_extra, field_consts, filt: the field's kept points,
            their fades, its constants and its filter state (``ObstacleField``).
        state, law, geometry, corners, board_local: the proposal's (``DirectionProposal``).
        pts: (N, 2) the remembered points with the human masked [m].
        x, y, yaw: the base pose in ``odom``.
        has_board, bx, by, byaw: whether the board pose is known, and that pose in ``base_link``.
        w0, w1: F_ext's x and y in ``base_link`` axes [N].
        dt_s: the cycle's period [s].
    """
    clear_base, clear_board = field_step(base_pts, base_extra, board_pts, board_extra,
                                         field_consts, filt, x, y, yaw, has_board, bx, by, byaw,
                                         dt_s)
    out = np.empty(3)
    blocked = False
    if geometry[G_ENABLED] != 0.0:
        fx, fy, _, _, _, _ = proposal_step_at(state, law, geometry, x, y, yaw, w0, w1, dt_s, pts,
                                              corners, board_local, has_board, bx, by, byaw)
        out[0] = filt[3] + fx
        out[1] = filt[4] + fy
        out[2] = filt[5] + 0.0  # (the Python sum of the two wrenches: −0.0 becomes 0.0)
        blocked = state[S_BLOCKED] != 0.0
    else:
        out[0] = filt[3]
        out[1] = filt[4]
        out[2] = filt[5]
    clearance = clear_board if clear_board < clear_base else clear_base  # Python's min
    return out, blocked, clearance
