"""Validation and staleness checks of the controller's inputs (no input reaches the maths unchecked).

Every check returns :class:`InputFault` records instead of raising: a bad sensor message is a runtime
condition the controller must survive (it commands a stop and reports the fault), not a programming
error.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass

import numpy as np

from loadshare._input_check_kernels import N_LIMITS, vectors_usable
from loadshare.arrays import all_finite
from loadshare.io_types import ControllerInputs, FloatArray, ScanInput, StatusCode
from loadshare.params import WatchdogParams

# A LaserScan's angles are float32 in sensor_msgs and the costmap projects them in float32: a
# physical scan starts within one turn and covers at most one turn (a 360° LIDAR exactly one).
_MAX_SCAN_ANGLE_RAD = 2.0 * math.pi
_SCAN_SPAN_TOLERANCE_RAD = 1e-3  # [rad] float32 rounding of n increments
_MAX_SCAN_RANGE_M = 1000.0  # [m] range_max beyond any LIDAR this robot carries
_MAX_YAW_RAD = 1.0e4  # [rad] |yaw| of odometry (an unwrapped yaw of 1600 turns is still a robot)
_MAX_SPEED = 100.0  # [m/s, rad/s] any measured base or joint velocity beyond this is not physical
_NUMERIC_KINDS = frozenset("iuf")  # integer, unsigned, float: not bool, complex, str or object
_FLOAT64 = np.dtype(np.float64)
_NO_RANGE = np.zeros(6)  # (read only) the joint range's placeholder when none is checked


@dataclass(frozen=True)
class InputFault:
    """One problem with one input.

    Attributes:
        code: ``STALE_INPUT`` or ``INVALID_INPUT``.
        input: which input (``wrench``, ``scan``, ``rear_scan``, ``odometry``, ``joints``, ``clock``).
        message: one line naming the field, the value and what is allowed.
    """

    code: StatusCode
    input: str
    message: str


def finite_float(value: object) -> float | None:
    """``value`` as a finite float, or None when it is not a finite real number.

    Booleans, strings, None, complex numbers, NaN, ±Inf and integers beyond the float range (a
    Python int can be larger than 1e308) are all None: the caller turns that into a fault.
    """
    if type(value) is float:  # the common case, without the abstract-base-class checks
        return value if math.isfinite(value) else None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        out = float(value)
    except (OverflowError, TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def numeric_array(value: object) -> FloatArray | None:
    """``value`` as a float64 array when it holds real numbers only (any shape), else None.

    Complex arrays are refused rather than silently losing their imaginary part; strings, None,
    objects and integers beyond the float range are refused too.
    """
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in _NUMERIC_KINDS:
            return None
        return raw.astype(np.float64)
    except (OverflowError, TypeError, ValueError):
        return None


def finite_vector_or_none(value: object, length: int) -> FloatArray | None:
    """``value`` as ``length`` finite float64 numbers, or None."""
    arr = numeric_array(value)
    if arr is None or arr.shape != (length,) or not all_finite(arr):
        return None
    return arr


def _stamp_faults(
    name: str, stamp_s: object, t_s: float, timeout_s: float, future_tolerance_s: float
) -> list[InputFault]:
    stamp = stamp_s if type(stamp_s) is float and math.isfinite(stamp_s) else finite_float(stamp_s)
    if stamp is None:
        return [
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.stamp_s = {stamp_s!r}: must be a finite time",
            )
        ]
    if stamp > t_s + future_tolerance_s:
        return [
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.stamp_s = {stamp:.4f}: in the future of the control clock {t_s:.4f}",
            )
        ]
    if t_s - stamp > timeout_s:
        return [
            InputFault(
                StatusCode.STALE_INPUT,
                name,
                f"{name} is {t_s - stamp:.3f} s old: must be at most {timeout_s:.3f} s",
            )
        ]
    return []


def check_scan(scan: ScanInput, name: str = "scan") -> list[InputFault]:
    """Structural checks of a LaserScan (values inside ``ranges_m`` may be NaN/Inf by REP 117).

    The ranges must be real numbers (a 1-D, non-empty array); the angles must describe at most one
    turn starting within one turn (beyond that they do not even fit the message's float32); the
    valid range must satisfy 0 <= range_min < range_max <= 1000 m.
    """
    faults: list[InputFault] = []
    ranges = numeric_array(scan.ranges_m)
    if ranges is None:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.ranges_m: must be real numbers [m] (not complex, strings or objects)",
            )
        )
    elif ranges.ndim != 1 or ranges.size == 0:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.ranges_m has shape {ranges.shape}: must be a non-empty 1-D array",
            )
        )
    values: dict[str, float] = {}
    for field_name in ("angle_min_rad", "angle_increment_rad", "range_min_m", "range_max_m"):
        v = getattr(scan, field_name)
        f = finite_float(v)
        if f is None:
            faults.append(
                InputFault(
                    StatusCode.INVALID_INPUT, name, f"{name}.{field_name} = {v!r}: must be finite"
                )
            )
        else:
            values[field_name] = f
    if faults:
        return faults
    assert ranges is not None
    a0, inc = values["angle_min_rad"], values["angle_increment_rad"]
    r_min, r_max = values["range_min_m"], values["range_max_m"]
    if abs(a0) > _MAX_SCAN_ANGLE_RAD:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.angle_min_rad = {a0!r}: must be within ±2π",
            )
        )
    span = abs(inc) * (ranges.size - 1)
    if inc == 0.0:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.angle_increment_rad = 0: must be non-zero",
            )
        )
    elif span > _MAX_SCAN_ANGLE_RAD + _SCAN_SPAN_TOLERANCE_RAD:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.angle_increment_rad = {inc!r}: {ranges.size} beams span {span:.4g} rad, "
                "must be at most one turn (2π)",
            )
        )
    if not 0.0 <= r_min < r_max <= _MAX_SCAN_RANGE_M:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.range_min_m/range_max_m = {r_min}/{r_max}: "
                f"need 0 <= range_min < range_max <= {_MAX_SCAN_RANGE_M:g}",
            )
        )
    return faults


def check_inputs(
    inputs: ControllerInputs,
    watchdog: WatchdogParams,
    expected_scan_beams: int | None = None,
    joint_range_rad: tuple[FloatArray, FloatArray] | None = None,
) -> list[InputFault]:
    """All faults of one cycle's inputs: types, shapes, finiteness, physical range, stamps.

    Args:
        inputs: the cycle's inputs.
        watchdog: timeouts per input, the future tolerance and the plausibility bounds
            (odometry position, joint range margin).
        expected_scan_beams: when given, a scan with another number of ranges is invalid.
        joint_range_rad: (lower, upper) joint limits [rad]; when given, a measured joint position
            outside [lower − margin, upper + margin] is invalid (``watchdog.joint_range_margin_rad``).

    Returns:
        The faults found; empty when every input is usable.
    """
    t = finite_float(inputs.t_s)
    if t is None:
        return [
            InputFault(
                StatusCode.INVALID_INPUT, "clock", f"t_s = {inputs.t_s!r}: must be a finite time"
            )
        ]
    faults: list[InputFault] = []
    tol = watchdog.future_tolerance_s
    if not _vectors_usable(inputs, watchdog, joint_range_rad, t):
        faults = _vector_faults(inputs, watchdog, joint_range_rad, t)
    for name, scan in (("scan", inputs.scan), ("rear_scan", inputs.rear_scan)):
        if scan is None:
            continue
        scan_faults = check_scan(scan, name)
        n = np.asarray(scan.ranges_m).size
        if not scan_faults and expected_scan_beams is not None and n != expected_scan_beams:
            scan_faults.append(
                InputFault(
                    StatusCode.INVALID_INPUT,
                    name,
                    f"{name}.ranges_m has {n} beams: expected {expected_scan_beams}",
                )
            )
        if not scan_faults:
            scan_faults += _stamp_faults(name, scan.stamp_s, t, watchdog.scan_timeout_s, tol)
        faults += scan_faults
    return faults


def _vectors_usable(
    inputs: ControllerInputs,
    watchdog: WatchdogParams,
    joint_range_rad: tuple[FloatArray, FloatArray] | None,
    t: float,
) -> bool:
    """The common case in one compiled call (:func:`~._input_check_kernels.vectors_usable`):
    float64 vectors of the right lengths and float stamps, every check passed. False also when
    unsure (another type): then :func:`_vector_faults` looks, and names the fault if there is one.
    """
    wrench, odometry, joints = inputs.wrench, inputs.odometry, inputs.joints
    vectors = (
        (getattr(wrench, "wrench_ft", None), 6),
        (getattr(odometry, "pose_odom", None), 3),
        (getattr(odometry, "twist_base", None), 3),
        (getattr(joints, "positions_rad", None), 6),
        (getattr(joints, "velocities_radps", None), 6),
    )
    arrays: list[FloatArray] = []
    for value, n in vectors:
        if type(value) is not np.ndarray or value.dtype != _FLOAT64 or value.shape != (n,):
            return False
        arrays.append(value)
    stamps = (getattr(wrench, "stamp_s", None), getattr(odometry, "stamp_s", None),
              getattr(joints, "stamp_s", None))
    if type(stamps[0]) is not float or type(stamps[1]) is not float \
            or type(stamps[2]) is not float:
        return False
    lower, upper = (_NO_RANGE, _NO_RANGE) if joint_range_rad is None else joint_range_rad
    for bound in (lower, upper):
        if type(bound) is not np.ndarray or bound.dtype != _FLOAT64 or bound.shape != (6,):
            return False
    return bool(vectors_usable(
        arrays[0], arrays[1], arrays[2], arrays[3], arrays[4], lower, upper,
        joint_range_rad is not None, stamps[0], stamps[1], stamps[2], t, _limits_of(watchdog)))


@functools.lru_cache(maxsize=16)
def _limits_of(watchdog: WatchdogParams) -> FloatArray:
    """The bounds :func:`~._input_check_kernels.vectors_usable` reads (its ``L_*`` entries)."""
    limits = np.array([
        _MAX_SPEED, _MAX_YAW_RAD, watchdog.max_odometry_position_m,
        watchdog.joint_range_margin_rad, watchdog.future_tolerance_s, watchdog.wrench_timeout_s,
        watchdog.odometry_timeout_s, watchdog.joints_timeout_s,
    ], dtype=np.float64)
    assert limits.size == N_LIMITS
    limits.setflags(write=False)
    return limits


def _vector_faults(
    inputs: ControllerInputs,
    watchdog: WatchdogParams,
    joint_range_rad: tuple[FloatArray, FloatArray] | None,
    t: float,
) -> list[InputFault]:
    """The faults of the wrench, the odometry and the joints: each one's values, then its stamp."""
    faults: list[InputFault] = []
    tol = watchdog.future_tolerance_s

    # (name, the input, its (field, length) vectors, timeout, what the message says is allowed)
    vector_inputs = (
        (
            "wrench",
            inputs.wrench,
            (("wrench_ft", 6),),
            watchdog.wrench_timeout_s,
            "wrench.wrench_ft: must be 6 finite real numbers [N, N·m]",
        ),
        (
            "odometry",
            inputs.odometry,
            (("pose_odom", 3), ("twist_base", 3)),
            watchdog.odometry_timeout_s,
            "odometry.pose_odom/twist_base: must be 3 finite real numbers each",
        ),
        (
            "joints",
            inputs.joints,
            (("positions_rad", 6), ("velocities_radps", 6)),
            watchdog.joints_timeout_s,
            "joints.positions_rad/velocities_radps: must be 6 finite real numbers each",
        ),
    )
    for name, value, vectors, timeout_s, allowed in vector_inputs:
        arrays = {f: finite_vector_or_none(getattr(value, f, None), n) for f, n in vectors}
        if any(a is None for a in arrays.values()):
            faults.append(InputFault(StatusCode.INVALID_INPUT, name, allowed))
            continue
        range_fault = _range_fault(name, arrays, watchdog, joint_range_rad)
        if range_fault is not None:
            faults.append(range_fault)
        else:
            faults += _stamp_faults(name, getattr(value, "stamp_s", None), t, timeout_s, tol)
    return faults


def _range_fault(
    name: str,
    arrays: dict[str, FloatArray | None],
    watchdog: WatchdogParams,
    joint_range_rad: tuple[FloatArray, FloatArray] | None,
) -> InputFault | None:
    """A physically impossible value of a well-formed input (odometry position, joint position)."""
    pose, q = arrays.get("pose_odom"), arrays.get("positions_rad")
    for key in ("twist_base", "velocities_radps"):
        v = arrays.get(key)
        if v is not None and float(np.max(np.abs(v))) > _MAX_SPEED:
            return InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.{key} = {v.tolist()}: every element must be within ±{_MAX_SPEED:g}",
            )
    if pose is not None and abs(pose[2]) > _MAX_YAW_RAD:
        return InputFault(
            StatusCode.INVALID_INPUT,
            name,
            f"odometry.pose_odom yaw = {pose[2]:.6g}: must be within ±{_MAX_YAW_RAD:g} rad",
        )
    if pose is not None:
        xy = pose[:2]
        bound = watchdog.max_odometry_position_m
        if float(np.max(np.abs(xy))) > bound:
            return InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"odometry.pose_odom = ({xy[0]:.6g}, {xy[1]:.6g}): x and y must be within "
                f"±{bound:g} m (watchdog.max_odometry_position_m)",
            )
    if q is not None and joint_range_rad is not None:
        margin = watchdog.joint_range_margin_rad
        lower, upper = joint_range_rad
        outside = np.flatnonzero((q < lower - margin) | (q > upper + margin))
        if outside.size:
            j = int(outside[0])
            return InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"joints.positions_rad[{j}] = {q[j]:.6g}: must be within "
                f"[{lower[j] - margin:.4f}, {upper[j] + margin:.4f}] rad (joint range ± "
                "watchdog.joint_range_margin_rad)",
            )
    return None
