"""Cost of one safety-filter call with a full 1081-beam scan (``safety_filter_us_p50`` of the bench).

Three closed loops on exact synthetic scans (a kinematic base that follows the filtered command):
``cruise`` — pulled at 0.3 m/s through a room with boxes and walls (thesis speeds, the usual case);
``wall`` — pushed at 1.1 m/s straight into a wall (the filter brakes the whole way: the worst
case for the rows); ``turn`` — spinning at 1.5 rad/s in a 1.5 m corridor. Medians and p99 are of
wall-clock time per call on whatever else the machine runs; compare figures of the same run.
"""

from __future__ import annotations

import math
import time

import numpy as np

from loadshare.io_types import FloatArray
from loadshare.params import LimitsParams, SafetyParams
from loadshare.safety.filter import SafetyFilter
from loadshare.synthetic import Box2D, cast_rays_2d

_LASER_XY = np.array([0.393, 0.0])
_BEAMS = 1081
_DT = 0.01


def _scan(pose: FloatArray, boxes: list[Box2D]) -> FloatArray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    origin = pose[:2] + np.array([[c, -s], [s, c]]) @ _LASER_XY
    angles = -0.75 * math.pi + np.arange(_BEAMS) * 1.5 * math.pi / (_BEAMS - 1)
    r = cast_rays_2d(origin, pose[2] + angles, boxes, 10.0)
    hit = np.isfinite(r)
    return _LASER_XY + np.column_stack([r[hit] * np.cos(angles[hit]), r[hit] * np.sin(angles[hit])])


def _loop(flt: SafetyFilter, twist: FloatArray, boxes: list[Box2D], steps: int) -> list[float]:
    pose = np.zeros(3)
    prev = np.zeros(3)
    samples = []
    for _ in range(steps):
        pts = _scan(pose, boxes)
        t0 = time.perf_counter()
        u = flt.filter(twist, pts, _DT, prev).twist_base
        samples.append(time.perf_counter() - t0)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + _DT * np.array([c * u[0] - s * u[1], s * u[0] + c * u[1], u[2]])
        prev = u
    return samples


def bench_safety_filter(steps_per_scene: int = 300) -> dict[str, float]:
    """Median and p99 [µs] of :meth:`SafetyFilter.filter` with 1081-beam scans.

    Args:
        steps_per_scene: control steps of each of the three closed loops (≥ 500 calls in all
            with the default).

    Returns:
        ``safety_filter_us_p50``/``_p99`` over all calls, and ``safety_filter_<scene>_us_p50`` per
        scene (cruise, wall, turn), ``safety_filter_calls``. A short untimed run of each scene
        first loads (or compiles) the numba kernels: the figures are the steady-state cost.
    """
    flt = SafetyFilter(SafetyParams(), LimitsParams())
    scenes = {
        "cruise": (np.array([0.3, 0.05, 0.05]),
                   [Box2D((1.3, 0.5), (0.356, 0.356)), Box2D((1.0, -0.9), (0.356, 0.356)),
                    Box2D((0.0, 1.5), (6.0, 0.1)), Box2D((0.0, -1.5), (6.0, 0.1))]),
        "wall": (np.array([1.1, 0.0, 0.0]), [Box2D((2.0, 0.0), (0.2, 6.0))]),
        "turn": (np.array([0.0, 0.0, 1.5]), [Box2D((0.0, 0.8), (6.0, 0.1)), Box2D((0.0, -0.8), (6.0, 0.1))]),
    }
    out: dict[str, float] = {}
    everything: list[float] = []
    for twist, boxes in scenes.values():  # warm-up, off the clock
        _loop(flt, twist, boxes, 10)
    for name, (twist, boxes) in scenes.items():
        s = np.asarray(_loop(flt, twist, boxes, steps_per_scene)) * 1e6
        out[f"safety_filter_{name}_us_p50"] = float(np.percentile(s, 50))
        everything.extend(s.tolist())
    allcalls = np.asarray(everything)
    out["safety_filter_us_p50"] = float(np.percentile(allcalls, 50))
    out["safety_filter_us_p99"] = float(np.percentile(allcalls, 99))
    out["safety_filter_calls"] = float(allcalls.size)
    return out
