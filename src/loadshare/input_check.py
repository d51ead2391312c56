"""Validation and staleness checks of the controller's inputs (no input reaches the maths unchecked).

Every check returns :class:`InputFault` records instead of raising: a bad sensor message is a runtime
condition the controller must survive (it commands a stop and reports the fault), not a programming
error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from loadshare.arrays import all_finite
from loadshare.io_types import ControllerInputs, ScanInput, StatusCode
from loadshare.params import WatchdogParams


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


def _vector_ok(value: object, length: int) -> bool:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return arr.shape == (length,) and all_finite(arr)


def _stamp_faults(
    name: str, stamp_s: object, t_s: float, timeout_s: float, future_tolerance_s: float
) -> list[InputFault]:
    if (
        isinstance(stamp_s, bool)
        or not isinstance(stamp_s, (int, float))
        or not math.isfinite(stamp_s)
    ):
        return [
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.stamp_s = {stamp_s!r}: must be a finite time",
            )
        ]
    if stamp_s > t_s + future_tolerance_s:
        return [
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.stamp_s = {stamp_s:.4f}: in the future of the control clock {t_s:.4f}",
            )
        ]
    if t_s - stamp_s > timeout_s:
        return [
            InputFault(
                StatusCode.STALE_INPUT,
                name,
                f"{name} is {t_s - stamp_s:.3f} s old: must be at most {timeout_s:.3f} s",
            )
        ]
    return []


def check_scan(scan: ScanInput, name: str = "scan") -> list[InputFault]:
    """Structural checks of a LaserScan (values inside ``ranges_m`` may be NaN/Inf by REP 117)."""
    faults: list[InputFault] = []
    ranges = np.asarray(scan.ranges_m)
    if ranges.ndim != 1 or ranges.size == 0:
        faults.append(
            InputFault(
                StatusCode.INVALID_INPUT,
                name,
                f"{name}.ranges_m has shape {ranges.shape}: must be a non-empty 1-D array",
            )
        )
    for field_name in ("angle_min_rad", "angle_increment_rad", "range_min_m", "range_max_m"):
        v = getattr(scan, field_name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            faults.append(
                InputFault(
                    StatusCode.INVALID_INPUT, name, f"{name}.{field_name} = {v!r}: must be finite"
                )
            )
    if not faults:
        if scan.angle_increment_rad == 0.0:
            faults.append(
                InputFault(
                    StatusCode.INVALID_INPUT,
                    name,
                    f"{name}.angle_increment_rad = 0: must be non-zero",
                )
            )
        if not 0.0 <= scan.range_min_m < scan.range_max_m:
            faults.append(
                InputFault(
                    StatusCode.INVALID_INPUT,
                    name,
                    f"{name}.range_min_m/range_max_m = {scan.range_min_m}/{scan.range_max_m}: "
                    "need 0 <= range_min < range_max",
                )
            )
    return faults


def check_inputs(
    inputs: ControllerInputs, watchdog: WatchdogParams, expected_scan_beams: int | None = None
) -> list[InputFault]:
    """All faults of one cycle's inputs: shapes, finiteness, stamps (stale or from the future).

    Args:
        inputs: the cycle's inputs.
        watchdog: timeouts per input.
        expected_scan_beams: when given, a scan with another number of ranges is invalid.

    Returns:
        The faults found; empty when every input is usable.
    """
    t = inputs.t_s
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        return [
            InputFault(StatusCode.INVALID_INPUT, "clock", f"t_s = {t!r}: must be a finite time")
        ]
    faults: list[InputFault] = []
    tol = watchdog.future_tolerance_s

    # (name, the input, its (field, length) vectors, timeout, what the message says is allowed)
    vector_inputs = (
        (
            "wrench",
            inputs.wrench,
            (("wrench_ft", 6),),
            watchdog.wrench_timeout_s,
            "wrench.wrench_ft: must be 6 finite numbers [N, N·m]",
        ),
        (
            "odometry",
            inputs.odometry,
            (("pose_odom", 3), ("twist_base", 3)),
            watchdog.odometry_timeout_s,
            "odometry.pose_odom/twist_base: must be 3 finite numbers each",
        ),
        (
            "joints",
            inputs.joints,
            (("positions_rad", 6), ("velocities_radps", 6)),
            watchdog.joints_timeout_s,
            "joints.positions_rad/velocities_radps: must be 6 finite numbers each",
        ),
    )
    for name, value, vectors, timeout_s, allowed in vector_inputs:
        if value is None or not all(_vector_ok(getattr(value, f), n) for f, n in vectors):
            faults.append(InputFault(StatusCode.INVALID_INPUT, name, allowed))
        else:
            faults += _stamp_faults(name, value.stamp_s, t, timeout_s, tol)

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
