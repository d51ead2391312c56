"""Simulated sensors as the real drivers publish them, with noise, rates and injected faults.

- F/T sensor (Robotiq FT 300): the wrench the tool side exerts on the sensor, in ``ft_sensor`` axes,
  at 100 Hz with Gaussian noise (σ 0.1 N; 0.05, 0.05, 0.03 N·m). MuJoCo's force/torque sensors
  report the force the parent exerts on the child subtree, so the simulator negates them.
- LIDAR (Hokuyo UST-10LX): 1081 beams over 270° at 40 Hz from the ``laser`` frame. Only geom
  groups 0 (obstacles) and 1 (the human) are seen: the robot and the board (group 3) are excluded.
  The rays are cast in the scan plane against the horizontal cross-sections of the visible geoms
  (rectangles of the boxes and walls, circles of the cylinders and of the human's leg capsules) by
  :mod:`loadshare.sim.planar_raycast`, compiled, with MuJoCo's own ray-geom arithmetic and culled
  by angle: the ranges are those of ``mujoco.mj_multiRay`` (to the bit in the built-in worlds),
  about 13 times faster. A scan that sees anything else (a tilted geom, another geom type, a box
  top at the scan height) is cast by ``mj_multiRay`` itself. REP 117 values: no return within
  ``range_max_m`` (or a dropout) → +Inf; a true range below ``range_min_m`` → -Inf; otherwise the
  true range with the range errors of :mod:`loadshare.sim.lidar_errors`, clipped into
  [range_min, range_max) and quantised. By default (``docs/sensors.md``; UST-10LX datasheet:
  ±40 mm accuracy, repeatability σ < 30 mm): random noise σ 0.015 m (optionally growing with
  range), a per-surface bias of σ 0.015 m drawn once per episode, mixed pixels at depth edges
  (footprint 0.25°, sub-rays blended by echo power), range by reflectance (an obstacle's optional
  ``reflectance``, default 1: a surface of reflectance ρ is seen up to ``range_max · √ρ``),
  dropouts (0.1 % of strong echoes, more for weak ones), whole millimetres.
  ``LIDAR_STRESS_SETTING`` (``scan_noise_m: 0.04`` and every other term off) is the earlier model
  (independent N(0, 0.04 m) per beam), to the bit.
- Rear LIDAR (optional, ``rear_lidar: true`` in the scenario's ``sensors``): a second UST-10LX with
  the same beam model, rate and noise at the ``rear_laser`` frame (yaw π, facing back). It lies
  inside the chassis collision box, which its rays do not see (group 3). Its messages go through
  their own channel ``rear_scan`` (frame ``rear_laser``), so fault windows can target it.
- Odometry (Ridgeback driver): pose of ``base_link`` in ``odom`` and twist in ``base_link`` at 50
  Hz, taken from the planar joints (no wheel slip, so no drift; optional Gaussian noise).
- Joint states (UR driver): the six arm joints at 125 Hz (optional Gaussian noise).

Faults are time windows per sensor: ``dropout`` (samples are lost), ``nan`` (every value NaN),
``spike`` (``magnitude`` added to every value) and ``delay`` (delivered ``delay_s`` late, stamped
with the measurement time). A :class:`SensorChannel` applies them between sampling and delivery.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar, cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from loadshare.arrays import FloatArray
from loadshare.errors import ParameterError
from loadshare.io_types import JointStateInput, OdometryInput, ScanInput, WrenchInput
from loadshare.params import Vec3, require_bool, require_choice, require_scalar, require_vector
from loadshare.sim._lidar_errors_kernels import blend_rows, finish_beams, mix_planar, single_beams
from loadshare.sim._planar_raycast_kernels import (
    SECTION_FIELDS,
    cast_lidar_planar,
    fan_directions,
)
from loadshare.sim.lidar_errors import (
    LIDAR_STRESS_SETTING,
    MIN_POWER_RANGE_M,
    SUBRAYS,
    WEAK_RETURN_EXPONENT,
    draw_surface_biases,
    edge_beams,
    subray_offsets,
)
from loadshare.sim.planar_raycast import ray_visible_geoms
from loadshare.sim.schema import key, non_negative, positive, require_mapping

__all__ = [
    "FAULT_KINDS",
    "LIDAR_GEOMGROUP",
    "LIDAR_STRESS_SETTING",
    "SENSOR_NAMES",
    "FaultSpec",
    "Lidar",
    "SensorChannel",
    "SensorParams",
    "ft_noise_sigma",
    "parse_faults",
]

SENSOR_NAMES = ("wrench", "scan", "rear_scan", "odometry", "joints")
FAULT_KINDS = ("dropout", "nan", "spike", "delay")
LIDAR_GEOMGROUP = np.array([1, 1, 0, 0, 0, 0], dtype=np.uint8)  # obstacles (0) and the human (1)
_EMPTY = np.zeros(0)


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class SensorParams:
    """Rates and noise of the simulated sensors (docs/spec.md §4 datasheets), and the optional rear LIDAR."""

    ft_rate_hz: float = 100.0  # [Hz] FT 300
    ft_noise_force_n: float = 0.1  # [N] σ per force axis
    ft_noise_torque_nm: Vec3 = (0.05, 0.05, 0.03)  # [N·m] σ of mx, my, mz
    scan_rate_hz: float = 40.0  # [Hz] UST-10LX
    scan_beams: int = 1081  # [-]
    scan_fov_rad: float = 1.5 * math.pi  # [rad] 270°
    scan_range_min_m: float = 0.06  # [m]
    scan_range_max_m: float = 10.0  # [m]
    scan_noise_m: float = 0.015  # [m] σ of the random range noise at zero range (docs/sensors.md)
    scan_noise_per_m: float = 0.0  # [m/m] growth of that σ per metre of range
    scan_bias_m: float = 0.015  # [m] σ of the per-surface (per-geom) bias, drawn once per episode
    scan_beam_divergence_rad: float = math.radians(0.25)  # [rad] footprint width (mixed pixels; 0 off)
    scan_dropout_prob: float = 0.001  # [-] probability that a strong echo is lost (+Inf)
    scan_weak_return_dropouts: bool = True  # [-] weak echoes (dark, far) drop out more
    scan_resolution_m: float = 0.001  # [m] quantum of the reported ranges (0: continuous)
    odom_rate_hz: float = 50.0  # [Hz] Ridgeback odometry
    odom_noise_position_m: float = 0.0  # [m] σ of x, y (0: ideal wheel odometry)
    odom_noise_yaw_rad: float = 0.0  # [rad] σ of yaw
    odom_noise_twist: float = 0.0  # [m/s, rad/s] σ of each twist component
    joint_rate_hz: float = 125.0  # [Hz] UR CB3 driver
    joint_noise_position_rad: float = 0.0  # [rad] σ
    joint_noise_velocity_radps: float = 0.0  # [rad/s] σ
    rear_lidar: bool = False  # [-] a second LIDAR at rear_laser (same scan_* model)

    def __post_init__(self) -> None:
        require_bool("rear_lidar", self.rear_lidar)
        require_bool("scan_weak_return_dropouts", self.scan_weak_return_dropouts)
        for name in (
            "ft_rate_hz",
            "scan_rate_hz",
            "odom_rate_hz",
            "joint_rate_hz",
            "scan_fov_rad",
            "scan_range_max_m",
        ):
            _set(
                self,
                name,
                require_scalar(name, getattr(self, name), min_value=0.0, strict_min=True),
            )
        for name in (
            "ft_noise_force_n",
            "scan_noise_m",
            "scan_noise_per_m",
            "scan_bias_m",
            "scan_beam_divergence_rad",
            "scan_resolution_m",
            "odom_noise_position_m",
            "odom_noise_yaw_rad",
            "odom_noise_twist",
            "joint_noise_position_rad",
            "joint_noise_velocity_radps",
            "scan_range_min_m",
        ):
            _set(self, name, require_scalar(name, getattr(self, name), min_value=0.0))
        _set(
            self,
            "ft_noise_torque_nm",
            require_vector("ft_noise_torque_nm", self.ft_noise_torque_nm, 3, min_value=0.0),
        )
        if (
            isinstance(self.scan_beams, bool)
            or not isinstance(self.scan_beams, int)
            or self.scan_beams < 2
        ):
            raise ParameterError("scan_beams", self.scan_beams, "must be an integer >= 2")
        _set(
            self,
            "scan_dropout_prob",
            require_scalar("scan_dropout_prob", self.scan_dropout_prob, min_value=0.0, max_value=1.0),
        )
        if self.scan_beam_divergence_rad > 2.0 * self.scan_angle_increment_rad:
            raise ParameterError(
                "scan_beam_divergence_rad",
                self.scan_beam_divergence_rad,
                f"must be <= two angular steps ({2.0 * self.scan_angle_increment_rad:.6g} rad)",
            )
        if self.scan_range_min_m >= self.scan_range_max_m:
            raise ParameterError(
                "scan_range_min_m", self.scan_range_min_m, "must be < scan_range_max_m"
            )

    @property
    def scan_angle_min_rad(self) -> float:
        """Angle of the first beam in the ``laser`` frame [rad]."""
        return -0.5 * self.scan_fov_rad

    @property
    def scan_angle_increment_rad(self) -> float:
        """Angle between beams [rad]."""
        return self.scan_fov_rad / (self.scan_beams - 1)


@dataclass(frozen=True)
class FaultSpec:
    """A fault window on one sensor stream.

    Attributes:
        sensor: ``wrench``, ``scan``, ``rear_scan`` (needs the rear LIDAR), ``odometry`` or
            ``joints``.
        kind: ``dropout``, ``nan``, ``spike`` or ``delay``.
        start_s, end_s: the window [s) on the measurement time.
        magnitude: value added to every reading (``spike``).
        delay_s: extra latency [s] (``delay``).
    """

    sensor: str
    kind: str
    start_s: float
    end_s: float
    magnitude: float = 0.0
    delay_s: float = 0.0

    def active(self, t_s: float) -> bool:
        """Whether the window covers measurement time ``t_s``."""
        return self.start_s <= t_s < self.end_s

    @classmethod
    def from_mapping(cls, data: object, prefix: str) -> FaultSpec:
        """Parse ``{sensor, kind, start_s, end_s, magnitude?, delay_s?}``."""
        kind_value = data.get("kind") if isinstance(data, Mapping) else None
        kind = require_choice(key(prefix, "kind"), kind_value, FAULT_KINDS)
        extra = {"spike": ("magnitude",), "delay": ("delay_s",)}.get(kind, ())
        d = require_mapping(prefix, data, required=("sensor", "kind", "start_s", "end_s", *extra))
        start = non_negative(key(prefix, "start_s"), d["start_s"])
        end = require_scalar(key(prefix, "end_s"), d["end_s"], min_value=start, strict_min=True)
        return cls(
            sensor=require_choice(key(prefix, "sensor"), d["sensor"], SENSOR_NAMES),
            kind=kind,
            start_s=start,
            end_s=end,
            magnitude=require_scalar(key(prefix, "magnitude"), d.get("magnitude", 0.0)),
            delay_s=positive(key(prefix, "delay_s"), d["delay_s"]) if kind == "delay" else 0.0,
        )


M = TypeVar("M", WrenchInput, ScanInput, OdometryInput, JointStateInput)
Message = WrenchInput | ScanInput | OdometryInput | JointStateInput


def _map_values(msg: Message, f: Callable[[FloatArray], FloatArray]) -> Message:
    """The same message with ``f`` applied to each of its value arrays."""
    if isinstance(msg, WrenchInput):
        return dataclasses.replace(msg, wrench_ft=f(msg.wrench_ft))
    if isinstance(msg, ScanInput):
        return dataclasses.replace(msg, ranges_m=f(msg.ranges_m))
    if isinstance(msg, OdometryInput):
        return dataclasses.replace(msg, pose_odom=f(msg.pose_odom), twist_base=f(msg.twist_base))
    return dataclasses.replace(
        msg, positions_rad=f(msg.positions_rad), velocities_radps=f(msg.velocities_radps)
    )


def _nan_like(a: FloatArray) -> FloatArray:
    return np.full_like(a, np.nan)


class SensorChannel(Generic[M]):
    """Between a sensor and the controller: applies fault windows and delivers with latency."""

    def __init__(self, name: str, faults: Sequence[FaultSpec] = ()) -> None:
        self.name = name
        self.faults = tuple(f for f in faults if f.sensor == name)
        self._queue: list[tuple[float, int, M]] = []
        self._count = 0
        self.latest: M | None = None

    def push(self, msg: M, t_meas_s: float) -> None:
        """Hand over one sample measured at ``t_meas_s`` (it may be lost, corrupted or delayed)."""
        delay = 0.0
        for f in self.faults:
            if not f.active(t_meas_s):
                continue
            if f.kind == "dropout":
                return
            if f.kind == "nan":
                msg = cast(M, _map_values(msg, _nan_like))
            elif f.kind == "spike":
                msg = cast(M, _map_values(msg, functools.partial(np.add, f.magnitude)))
            else:
                delay += f.delay_s
        self._queue.append((t_meas_s + delay, self._count, msg))
        self._count += 1

    def poll(self, t_now_s: float) -> bool:
        """Deliver every sample due by ``t_now_s``; True when at least one arrived."""
        queue = self._queue
        if not queue:
            return False
        limit = t_now_s + 1e-12
        due = [q for q in queue if q[0] <= limit]
        if not due:
            return False
        self._queue = [q for q in queue if q[0] > limit] if len(due) < len(queue) else []
        self.latest = due[0][2] if len(due) == 1 else max(due, key=lambda q: (q[0], q[1]))[2]
        return True


def ft_noise_sigma(params: SensorParams) -> FloatArray:
    """(6,) noise σ of the F/T channels [N, N·m]."""
    return np.array([params.ft_noise_force_n] * 3 + list(params.ft_noise_torque_nm))


class Lidar:
    """A planar LIDAR by ray casting from a laser body (``laser``, ``rear_laser``) of a compiled model.

    Each scan is cast in the plane by :mod:`loadshare.sim.planar_raycast` when every geom it can see
    is an upright box, cylinder or capsule (the obstacles, walls and the human's legs always are),
    with MuJoCo's arithmetic, so the ranges are ``mujoco.mj_multiRay``'s; otherwise (a tilted laser,
    a tilted geom, another geom type, or a box or cylinder whose top or bottom is within 1 nm of
    the scan height) by ``mj_multiRay`` itself. ``last_used_planar`` tells which one cast the last
    scan. The visible geoms (groups :data:`LIDAR_GEOMGROUP`, not transparent, static ones included,
    no body excluded: ``mj_multiRay``'s rules) and their types are taken from the model once, at
    construction; their poses and sizes are read at every scan.

    Args:
        model: the compiled model.
        laser_body_id: the body whose origin and x axis are the scanner's centre and 0 rad beam.
        params: beam model, range limits and noise (the ``scan_*`` fields).
        frame: the ``frame`` of the messages it makes.
        planar: False casts every scan with ``mj_multiRay`` (for comparisons).
        reflectance: geom id → reflectance in [0, 1] of the obstacles; 1 for any other geom.

    The range errors (:mod:`loadshare.sim.lidar_errors`) need the episode's per-surface biases:
    :meth:`draw_surface_biases` draws them (until then they are 0).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        laser_body_id: int,
        params: SensorParams,
        frame: str = "laser",
        *,
        planar: bool = True,
        reflectance: Mapping[int, float] | None = None,
    ) -> None:
        self.model = model
        self.body_id = laser_body_id
        self.params = params
        self.frame = frame
        self.planar = planar
        n = params.scan_beams
        angles = params.scan_angle_min_rad + params.scan_angle_increment_rad * np.arange(n)
        self._cos = np.cos(angles)
        self._sin = np.sin(angles)
        self._vec = np.zeros((n, 3))
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n)
        self._geom_ids = ray_visible_geoms(model, LIDAR_GEOMGROUP)
        self._geom_types = model.geom_type[self._geom_ids].astype(np.int64)
        k = self._geom_ids.size
        self._kinds = np.zeros(k, dtype=np.int64)
        self._section_ids = np.zeros(k, dtype=np.int64)
        self._sections = np.zeros((k, SECTION_FIELDS))
        self.last_used_planar = False
        self._bias = np.zeros(model.ngeom)
        self._reflectance = np.ones(model.ngeom)
        if reflectance is not None:
            for g, rho in reflectance.items():
                self._reflectance[int(g)] = rho
        self._dark = bool(np.any(self._reflectance[self._geom_ids] < 1.0))
        self._sub_offsets = subray_offsets(params.scan_beam_divergence_rad)
        self._angles = angles
        p = params
        self._earlier_model = not self._dark and not (
            p.scan_bias_m or p.scan_noise_per_m or p.scan_beam_divergence_rad
            or p.scan_dropout_prob or p.scan_weak_return_dropouts or p.scan_resolution_m
        )

    @property
    def surface_biases_m(self) -> FloatArray:
        """(ngeom,) the range bias of every geom for this episode [m] (0 for unseen geoms)."""
        return self._bias.copy()

    def draw_surface_biases(self, rng: np.random.Generator) -> None:
        """Draw this episode's per-surface range biases (one per visible geom, in id order) from
        ``rng``; draws nothing when ``scan_bias_m`` is 0."""
        self._bias = draw_surface_biases(
            rng, self._geom_ids, self.model.ngeom, self.params.scan_bias_m
        )

    @property
    def hit_geom_ids(self) -> NDArray[np.int32]:
        """(n,) the geom each beam of the last :meth:`true_ranges` hit, -1 where none."""
        return self._geomid.copy()

    def true_ranges(self, data: mujoco.MjData) -> FloatArray:
        """(n,) exact distances to the first visible geom, -1 where nothing is within range [m].

        ``mj_multiRay`` also reports hits beyond its cutoff on geoms whose bounding sphere reaches
        within it; they are -1 here whichever way the scan is cast.
        """
        p = self.params
        R = data.xmat[self.body_id]
        pnt = data.xpos[self.body_id]
        m = self.model
        used_planar = False
        if self.planar:
            used_planar = bool(
                cast_lidar_planar(
                    pnt,
                    R,
                    self._cos,
                    self._sin,
                    p.scan_angle_min_rad,
                    p.scan_angle_increment_rad,
                    self._geom_ids,
                    self._geom_types,
                    data.geom_xpos,
                    data.geom_xmat,
                    m.geom_size,
                    m.geom_rbound,
                    p.scan_range_max_m,
                    self._vec,
                    self._dist,
                    self._geomid,
                    self._kinds,
                    self._section_ids,
                    self._sections,
                )
            )
        else:
            fan_directions(R, self._cos, self._sin, self._vec)
        self.last_used_planar = used_planar
        if not used_planar:
            mujoco.mj_multiRay(
                m,
                data,
                pnt,
                self._vec.ravel(),
                LIDAR_GEOMGROUP,
                1,
                -1,
                self._geomid,
                self._dist,
                None,
                p.scan_beams,
                p.scan_range_max_m,
            )
            beyond = self._dist > p.scan_range_max_m
            self._dist[beyond] = -1.0
            self._geomid[beyond] = -1
        return self._dist.copy()

    def measure(self, data: mujoco.MjData, rng: np.random.Generator, stamp_s: float) -> ScanInput:
        """One LaserScan with the range errors of :mod:`loadshare.sim.lidar_errors`, REP 117 values.

        Random draws, in this order: the noise of every beam (``normal``, when σ > 0), then one
        uniform number per beam for the dropouts (when ``scan_dropout_prob`` > 0 or weak-return
        dropouts are on). With every new term off this is the earlier model's arithmetic, verbatim.
        """
        p = self.params
        true = self.true_ranges(data)
        if self._earlier_model:
            noisy = (
                true + rng.normal(0.0, p.scan_noise_m, true.shape)
                if p.scan_noise_m > 0
                else true.copy()
            )
            out = np.clip(noisy, p.scan_range_min_m, np.nextafter(p.scan_range_max_m, 0.0))
            out[(true < 0.0) | (true >= p.scan_range_max_m)] = np.inf
            out[(true >= 0.0) & (true < p.scan_range_min_m)] = -np.inf
        else:
            n = true.size
            ranges, signal = np.empty(n), np.empty(n)
            single_beams(
                true, self._geomid, self._bias, self._reflectance, MIN_POWER_RANGE_M, ranges, signal
            )
            if p.scan_beam_divergence_rad > 0.0:
                self._mix(data, ranges, signal)
            noise = rng.normal(0.0, 1.0, n) if p.scan_noise_m > 0 or p.scan_noise_per_m > 0 else _EMPTY
            drops = p.scan_dropout_prob > 0 or p.scan_weak_return_dropouts
            uniform = rng.random(n) if drops else _EMPTY
            out = np.empty(n)
            finish_beams(
                true, ranges, signal, noise, uniform, p.scan_noise_m, p.scan_noise_per_m,
                p.scan_range_min_m, p.scan_range_max_m, p.scan_resolution_m, p.scan_dropout_prob,
                0.5 * WEAK_RETURN_EXPONENT if p.scan_weak_return_dropouts else 0.0, out,
            )
        return ScanInput(
            ranges_m=out,
            angle_min_rad=p.scan_angle_min_rad,
            angle_increment_rad=p.scan_angle_increment_rad,
            range_min_m=p.scan_range_min_m,
            range_max_m=p.scan_range_max_m,
            stamp_s=stamp_s,
            frame=self.frame,
        )

    def _mix(self, data: mujoco.MjData, ranges: FloatArray, signal: FloatArray) -> None:
        """Mixed pixels, in place: the beams at depth edges recast as :data:`SUBRAYS` sub-rays and
        blended by echo power (their range and signal replaced). By the planar cast when the scan
        was (the same cross-sections), else by ``mj_multiRay``."""
        p = self.params
        m = self.model
        if self.last_used_planar and mix_planar(
            data.xpos[self.body_id], data.xmat[self.body_id], self._angles, self._sub_offsets,
            self._geom_ids, self._geom_types, data.geom_xpos, data.geom_xmat, m.geom_size,
            m.geom_rbound, p.scan_range_max_m, self._geomid, self._bias, self._reflectance,
            MIN_POWER_RANGE_M, self._kinds, self._section_ids, self._sections, ranges, signal,
        ):
            return
        edges = edge_beams(self._geomid)
        if not edges.size:
            return
        a = (self._angles[edges][:, None] + self._sub_offsets[None, :]).ravel()
        R = data.xmat[self.body_id].reshape(3, 3)
        vec = np.cos(a)[:, None] * R[:, 0] + np.sin(a)[:, None] * R[:, 1]
        geom = np.zeros(a.size, dtype=np.int32)
        dist = np.zeros(a.size)
        mujoco.mj_multiRay(
            m, data, data.xpos[self.body_id], vec.ravel(), LIDAR_GEOMGROUP, 1, -1,
            geom, dist, None, a.size, p.scan_range_max_m,
        )
        beyond = dist > p.scan_range_max_m
        dist[beyond] = -1.0
        geom[beyond] = -1
        blend_rows(
            dist.reshape(edges.size, SUBRAYS), geom.reshape(edges.size, SUBRAYS), edges,
            self._geomid, self._bias, self._reflectance, MIN_POWER_RANGE_M, ranges, signal,
        )


def parse_faults(data: object, prefix: str = "faults") -> tuple[FaultSpec, ...]:
    """Parse the optional ``faults`` list of a scenario."""
    if data is None:
        return ()
    if isinstance(data, (str, bytes, Mapping)) or not isinstance(data, Sequence):
        raise ParameterError(prefix, data, "must be a list of fault windows")
    return tuple(FaultSpec.from_mapping(f, f"{prefix}[{i}]") for i, f in enumerate(data))
