"""Compiled (numba) kernel of :mod:`loadshare.joint_limits`: the joint position-limit speed cap."""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, error_model="numpy")
def speed_fraction_toward_limit(
    distance_rad: float, margin_rad: float
) -> float:  # pragma: no cover (compiled)
    """clip(d / m, 0, 1): the share of the joint speed allowed toward a limit ``distance_rad`` away.

    With ``margin_rad`` ≤ 0: 1 short of the limit, 0 at or beyond it. (A fraction rather than the
    speed, so that a caller's ``-speed · f`` keeps the sign of a NaN as it always had.)
    """
    if margin_rad > 0.0:
        return min(max(distance_rad / margin_rad, 0.0), 1.0)
    return 1.0 if distance_rad > 0.0 else 0.0
