"""Compiled (numba) fast path of :mod:`loadshare.input_check`: whether a cycle's wrench, odometry
and joints are all usable, in one call.

The checks :func:`~loadshare.input_check.check_inputs` makes of well-formed vectors (finite; the
base and joint speeds, the odometry's yaw and position, the joint positions within their range and
margin; each stamp neither in the future of the clock nor older than its timeout), with the same
float comparisons. True means that the full checks find no fault in these three inputs; False
sends the cycle to them, and they name the fault (or find none: this path is a shortcut, never a
verdict of its own).
"""

from __future__ import annotations

import math

import numba

from loadshare.io_types import FloatArray

# the limits, one float64 array (what check_inputs passes)
L_MAX_SPEED = 0  # [m/s, rad/s] any measured base or joint velocity beyond this is not physical
L_MAX_YAW = 1  # [rad] |yaw| of odometry
L_MAX_POSITION = 2  # [m] |x|, |y| of odometry (watchdog.max_odometry_position_m)
L_JOINT_MARGIN = 3  # [rad] watchdog.joint_range_margin_rad
L_FUTURE = 4  # [s] watchdog.future_tolerance_s
L_WRENCH_TIMEOUT = 5  # [s]
L_ODOMETRY_TIMEOUT = 6  # [s]
L_JOINTS_TIMEOUT = 7  # [s]
N_LIMITS = 8


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _finite_within(v: FloatArray, bound: float) -> bool:  # pragma: no cover (compiled)
    """Every element finite and of magnitude at most ``bound``."""
    for x in v:  # noqa: SIM110 (a loop: numba compiles it without a generator)
        if not math.isfinite(x) or abs(x) > bound:
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _fresh(stamp: float, t: float, future_s: float, timeout_s: float) -> bool:  # pragma: no cover
    """A finite stamp neither beyond ``t + future_s`` nor older than ``timeout_s``."""
    return math.isfinite(stamp) and not stamp > t + future_s and not t - stamp > timeout_s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def vectors_usable(wrench_ft: FloatArray, pose_odom: FloatArray, twist_base: FloatArray,
                   positions_rad: FloatArray, velocities_radps: FloatArray, lower: FloatArray,
                   upper: FloatArray, check_range: bool, wrench_stamp_s: float,
                   odometry_stamp_s: float, joints_stamp_s: float, t_s: float,
                   limits: FloatArray) -> bool:  # pragma: no cover (compiled)
    """Whether the (6,) wrench, the (3,) pose and twist and the (6,) joint positions and rates
    (float64) pass every check of ``check_inputs``, their stamps included (``check_range``: the
    joint positions within [lower − margin, upper + margin])."""
    speed = limits[L_MAX_SPEED]
    future = limits[L_FUTURE]
    if not _finite_within(wrench_ft, math.inf):
        return False
    if not _fresh(wrench_stamp_s, t_s, future, limits[L_WRENCH_TIMEOUT]):
        return False
    if not _finite_within(twist_base, speed) or not _finite_within(pose_odom, math.inf):
        return False
    bound = limits[L_MAX_POSITION]
    if abs(pose_odom[2]) > limits[L_MAX_YAW] or abs(pose_odom[0]) > bound \
            or abs(pose_odom[1]) > bound:
        return False
    if not _fresh(odometry_stamp_s, t_s, future, limits[L_ODOMETRY_TIMEOUT]):
        return False
    if not _finite_within(velocities_radps, speed) or not _finite_within(positions_rad, math.inf):
        return False
    if check_range:
        margin = limits[L_JOINT_MARGIN]
        for i in range(6):
            q = positions_rad[i]
            if q < lower[i] - margin or q > upper[i] + margin:
                return False
    return _fresh(joints_stamp_s, t_s, future, limits[L_JOINTS_TIMEOUT])
