"""Human partner models: a scripted wrench (``force_profile``) and a walking ``leader``.

Both act on the board at ``board_end`` (the far end of the carried board) and both carry their share
of the board's weight: an upward force of ``weight_share`` × board weight at ``board_end``. With the
default share of one half, the human's support cancels the board's moment about the grasp exactly,
so the F/T sensor sees the gripper plus half the board, and the tare at the start (the partner
holding still) removes it. The *effort* of the human is the rest: the force and torque beyond that
support.

force_profile
    A sum of segments (step, pulse, ramp) of a wrench (force at ``board_end`` plus a couple), given
    in the robot frame (``base_link`` axes at each instant) or the world frame (``odom`` axes). The
    body stands ``stand_off_m`` beyond the hand along the board and ``side_offset_m`` to its left.
    Optionally the arm is not a pure force source: with ``hand_damping_nspm`` = c > 0 it also
    resists fast board motion, F −= c (v_board_end − v_hand), where the hand's own velocity v_hand
    follows the board's through a first-order low-pass of ``hand_follow_hz`` (steady motion is not
    braked). The built-in scenarios use c = 0.
leader
    The human walks a polyline of waypoints at ``speed_mps`` and holds the board through a compliant
    hand: the hand's rest point is ``reach_m`` in front of the body toward the board, and the hand
    pulls the board end toward it with a spring-damper (``stiffness_npm``, ``damping_nspm``),
    limited to ``force_limit_n``. When the robot lags, the spring stretches and the human slows down
    linearly, to a stop when the stretch reaches ``lag_threshold_m`` (they wait for the robot).
    How they start, stop, reverse and hesitate is the ``intent`` profile with minimum-jerk starts
    and stops (``accel_time_s``, ``stop_time_s``; :mod:`loadshare.sim.gait`). With
    ``stiffness_spread``/``damping_spread`` > 0 the hand's spring and damper are drawn per run,
    uniformly within ± that fraction, from the run's seeded generator (a person's arm is not a
    constant); at 0 nothing is drawn and the noise stream is unchanged. With ``turn_radius_m`` > 0
    they turn a corner on an arc of that radius rather than on the spot
    (:func:`loadshare.sim.gait.round_corners`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from loadshare.arrays import FloatArray
from loadshare.errors import ParameterError
from loadshare.params import Vec3, require_choice, require_scalar, require_vector
from loadshare.sim.gait import INTENTS, Gait, hesitation_windows, round_corners
from loadshare.sim.schema import (
    key,
    non_negative,
    positive,
    require_list,
    require_mapping,
    require_points,
)

HUMAN_MODELS = ("force_profile", "leader")
SEGMENT_KINDS = ("step", "pulse", "ramp")
WRENCH_FRAMES = ("robot", "world")


@dataclass(frozen=True)
class ForceSegment:
    """One piece of a force profile: a wrench scaled by a time window.

    Attributes:
        kind: ``step`` (on from ``start_s``), ``pulse`` (on for ``duration_s``) or ``ramp`` (rises
            linearly from 0 over ``duration_s``, then holds for ``hold_s``, then ends).
        start_s: start time [s].
        duration_s: pulse length or ramp rise time [s] (0 for a step).
        hold_s: how long a ramp holds its final value [s] (inf: until the end).
        force_n: (3,) force at ``board_end`` [N].
        torque_nm: (3,) couple [N·m].
    """

    kind: str
    start_s: float
    duration_s: float = 0.0
    hold_s: float = math.inf
    force_n: Vec3 = (0.0, 0.0, 0.0)
    torque_nm: Vec3 = (0.0, 0.0, 0.0)

    def factor(self, t_s: float) -> float:
        """The scale in [0, 1] of this segment's wrench at ``t_s``."""
        tau = t_s - self.start_s
        if tau < 0.0:
            return 0.0
        if self.kind == "step":
            return 1.0
        if self.kind == "pulse":
            return 1.0 if tau < self.duration_s else 0.0
        if tau >= self.duration_s + self.hold_s:
            return 0.0
        return min(tau / self.duration_s, 1.0)

    @classmethod
    def from_mapping(cls, data: object, prefix: str) -> ForceSegment:
        """Parse ``{kind, start_s, duration_s?, hold_s?, force_n?, torque_nm?}``."""
        kind_value = data.get("kind") if isinstance(data, Mapping) else None
        kind = require_choice(key(prefix, "kind"), kind_value, SEGMENT_KINDS)
        optional = {
            "step": ("force_n", "torque_nm"),
            "pulse": ("force_n", "torque_nm"),
            "ramp": ("force_n", "torque_nm", "hold_s"),
        }[kind]
        required = ("kind", "start_s") if kind == "step" else ("kind", "start_s", "duration_s")
        d = require_mapping(prefix, data, required=required, optional=optional)
        duration = 0.0 if kind == "step" else positive(key(prefix, "duration_s"), d["duration_s"])
        hold = math.inf if "hold_s" not in d else non_negative(key(prefix, "hold_s"), d["hold_s"])
        force = require_vector(key(prefix, "force_n"), d.get("force_n", (0.0, 0.0, 0.0)), 3)
        torque = require_vector(key(prefix, "torque_nm"), d.get("torque_nm", (0.0, 0.0, 0.0)), 3)
        return cls(
            kind=kind,
            start_s=non_negative(key(prefix, "start_s"), d["start_s"]),
            duration_s=duration,
            hold_s=hold,
            force_n=(force[0], force[1], force[2]),
            torque_nm=(torque[0], torque[1], torque[2]),
        )


@dataclass(frozen=True)
class ForceProfileSpec:
    """Parameters of the ``force_profile`` human (see the module docstring)."""

    frame: str = "robot"
    segments: tuple[ForceSegment, ...] = ()
    weight_share: float = 0.5  # [-] fraction of the board weight the human carries
    stand_off_m: float = 0.35  # [m] body centre beyond the hand, along the board
    side_offset_m: float = 0.0  # [m] body centre to the left (+) of the board's line
    hand_damping_nspm: float = (
        0.0  # [N·s/m] arm impedance against fast board motion (0: pure force)
    )
    hand_follow_hz: float = 0.5  # [Hz] how fast the hand's own motion follows the board's

    model: str = field(default="force_profile", init=False)

    def wrench_at(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """The effort force [N] and couple [N·m] at ``t_s`` in the profile's frame."""
        f, m = np.zeros(3), np.zeros(3)
        for seg in self.segments:
            s = seg.factor(t_s)
            if s:
                f += s * np.asarray(seg.force_n)
                m += s * np.asarray(seg.torque_nm)
        return f, m


@dataclass(frozen=True)
class LeaderSpec:
    """Parameters of the ``leader`` human (see the module docstring)."""

    waypoints_m: tuple[tuple[float, float], ...] = ()
    speed_mps: float = 0.3  # [m/s] preferred walking speed
    stiffness_npm: float = 150.0  # [N/m] hand spring
    damping_nspm: float = 20.0  # [N·s/m] hand damper
    force_limit_n: float = 40.0  # [N] largest horizontal hand force
    lag_threshold_m: float = 0.3  # [m] spring stretch at which the human stops and waits
    reach_m: float = 0.35  # [m] hand rest point in front of the body
    start_delay_s: float = 1.0  # [s] standing still before walking
    weight_share: float = 0.5  # [-] fraction of the board weight the human carries
    intent: str = "steady"  # steady | stop_and_go | reversing | hesitant (loadshare.sim.gait)
    accel_time_s: float = 0.0  # [s] minimum-jerk start (0: the speed steps)
    stop_time_s: float = 0.0  # [s] minimum-jerk stop at a stop point (0: a dead stop)
    pause_s: float = 1.5  # [s] standing at an intermediate stop (stop_and_go, reversing)
    hesitation_period_s: float = 4.0  # [s] mean time between hesitations (hesitant)
    hesitation_s: float = 1.5  # [s] length of a hesitation
    hesitation_factor: float = 0.4  # [-] speed fraction during a hesitation
    hesitation_ramp_s: float = 0.5  # [s] minimum-jerk transition into and out of a hesitation
    stiffness_spread: float = 0.0  # [-] hand stiffness drawn within ± this fraction (seeded)
    damping_spread: float = 0.0  # [-] hand damping drawn within ± this fraction (seeded)
    turn_radius_m: float = 0.0  # [m] corners walked on an arc of this radius (0: sharp corners)

    model: str = field(default="leader", init=False)


HumanSpec = ForceProfileSpec | LeaderSpec


def parse_human(data: object, prefix: str = "human") -> HumanSpec:
    """Parse the ``human`` section of a scenario."""
    model = require_choice(
        key(prefix, "model"), data.get("model") if isinstance(data, Mapping) else None, HUMAN_MODELS
    )
    if model == "force_profile":
        d = require_mapping(
            prefix,
            data,
            required=("model", "segments"),
            optional=(
                "frame",
                "weight_share",
                "stand_off_m",
                "side_offset_m",
                "hand_damping_nspm",
                "hand_follow_hz",
            ),
        )
        items = require_list(key(prefix, "segments"), d["segments"], min_length=1)
        segments = tuple(
            ForceSegment.from_mapping(s, f"{prefix}.segments[{i}]") for i, s in enumerate(items)
        )
        return ForceProfileSpec(
            frame=require_choice(key(prefix, "frame"), d.get("frame", "robot"), WRENCH_FRAMES),
            segments=segments,
            weight_share=require_scalar(
                key(prefix, "weight_share"),
                d.get("weight_share", 0.5),
                min_value=0.0,
                max_value=1.0,
            ),
            stand_off_m=non_negative(key(prefix, "stand_off_m"), d.get("stand_off_m", 0.35)),
            side_offset_m=require_scalar(key(prefix, "side_offset_m"), d.get("side_offset_m", 0.0)),
            hand_damping_nspm=non_negative(
                key(prefix, "hand_damping_nspm"), d.get("hand_damping_nspm", 0.0)
            ),
            hand_follow_hz=positive(key(prefix, "hand_follow_hz"), d.get("hand_follow_hz", 0.5)),
        )
    names = (
        "speed_mps",
        "stiffness_npm",
        "damping_nspm",
        "force_limit_n",
        "lag_threshold_m",
        "reach_m",
        "start_delay_s",
        "weight_share",
        "accel_time_s",
        "stop_time_s",
        "pause_s",
        "hesitation_period_s",
        "hesitation_s",
        "hesitation_factor",
        "hesitation_ramp_s",
        "stiffness_spread",
        "damping_spread",
        "turn_radius_m",
    )
    d = require_mapping(
        prefix, data, required=("model", "waypoints_m"), optional=(*names, "intent")
    )
    defaults = LeaderSpec()
    values: dict[str, float] = {}
    non_neg = (
        "damping_nspm", "start_delay_s", "reach_m", "accel_time_s", "stop_time_s", "turn_radius_m"
    )
    fractions = ("weight_share", "hesitation_factor")
    spreads = ("stiffness_spread", "damping_spread")
    for n in names:
        v = d.get(n, getattr(defaults, n))
        if n in non_neg or n in ("pause_s", "hesitation_ramp_s"):
            values[n] = non_negative(key(prefix, n), v)
        elif n in fractions:
            values[n] = require_scalar(key(prefix, n), v, min_value=0.0, max_value=1.0)
        elif n in spreads:
            values[n] = require_scalar(key(prefix, n), v, min_value=0.0, max_value=0.9)
        else:
            values[n] = positive(key(prefix, n), v)
    intent = require_choice(key(prefix, "intent"), d.get("intent", "steady"), INTENTS)
    return LeaderSpec(
        waypoints_m=require_points(key(prefix, "waypoints_m"), d["waypoints_m"]),
        intent=intent,
        **values,
    )


@dataclass
class HandState:
    """What the human does in one control period (all in ``odom``).

    Attributes:
        force_odom: (3,) total force on the board at ``board_end`` [N] (support included).
        torque_odom: (3,) couple on the board [N·m].
        effort_force_odom: (3,) force beyond the weight support [N].
        hand_position_odom: (3,) where the hand is [m].
        body_position_odom: (2,) body centre on the floor [m].
        body_yaw_rad: direction the body faces [rad].
        intent_speed_mps: the speed the partner means to walk at [m/s] (their profile, before
            slowing down for a lagging robot; 0 for a force profile).
    """

    force_odom: FloatArray
    torque_odom: FloatArray
    effort_force_odom: FloatArray
    hand_position_odom: FloatArray
    body_position_odom: FloatArray
    body_yaw_rad: float
    intent_speed_mps: float = 0.0


def _rot_z(yaw_rad: float, v: FloatArray) -> FloatArray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _unit_xy(v: FloatArray, fallback: FloatArray) -> FloatArray:
    n = math.hypot(v[0], v[1])
    return np.array([v[0] / n, v[1] / n]) if n > 1e-9 else fallback


class ForceProfileHuman:
    """The ``force_profile`` partner: a scripted wrench at the board end."""

    def __init__(self, spec: ForceProfileSpec, board_weight_n: float) -> None:
        self.spec = spec
        self._support = np.array([0.0, 0.0, spec.weight_share * board_weight_n])
        self._hand_velocity = np.zeros(3)

    def reset(self, board_end_odom: FloatArray, board_axis_odom: FloatArray) -> None:
        """The hand starts at rest."""
        self._hand_velocity = np.zeros(3)

    def update(
        self,
        t_s: float,
        dt_s: float,
        board_end_odom: FloatArray,
        board_end_velocity_odom: FloatArray,
        board_axis_odom: FloatArray,
        base_yaw_rad: float,
    ) -> HandState:
        """The hand wrench at ``t_s``: the profile, minus the arm's damping of fast board motion."""
        sp = self.spec
        f, m = sp.wrench_at(t_s)
        if sp.frame == "robot":
            f, m = _rot_z(base_yaw_rad, f), _rot_z(base_yaw_rad, m)
        if sp.hand_damping_nspm > 0.0:
            f = f - sp.hand_damping_nspm * (board_end_velocity_odom - self._hand_velocity)
            alpha = 1.0 - math.exp(-2.0 * math.pi * sp.hand_follow_hz * dt_s)
            self._hand_velocity = self._hand_velocity + alpha * (
                board_end_velocity_odom - self._hand_velocity
            )
        u = _unit_xy(board_axis_odom, np.array([1.0, 0.0]))
        body = (
            board_end_odom[:2]
            + self.spec.stand_off_m * u
            + self.spec.side_offset_m * np.array([-u[1], u[0]])
        )
        return HandState(
            force_odom=f + self._support,
            torque_odom=m,
            effort_force_odom=f,
            hand_position_odom=board_end_odom.copy(),
            body_position_odom=body,
            body_yaw_rad=math.atan2(u[1], u[0]),
        )


class LeaderHuman:
    """The ``leader`` partner: walks waypoints and pulls through a compliant hand.

    Args:
        spec: the leader's parameters.
        board_weight_n: weight of the carried board [N] (they support ``weight_share`` of it).
        rng: the run's seeded generator; drawn from only for a hand spread or hesitations.
    """

    def __init__(
        self, spec: LeaderSpec, board_weight_n: float, rng: np.random.Generator | None = None
    ) -> None:
        if not spec.waypoints_m:
            raise ParameterError(
                "human.waypoints_m", spec.waypoints_m, "must have at least 1 point"
            )
        self.spec = spec
        self._support = np.array([0.0, 0.0, spec.weight_share * board_weight_n])
        self._path = np.asarray(spec.waypoints_m, dtype=float)
        self._waypoints = [(float(x), float(y)) for x, y in self._path]
        self._pos = np.zeros(2)
        self._vel = np.zeros(2)
        self._next = 0
        self._hand_z = 0.0
        self.stiffness_npm = spec.stiffness_npm
        self.damping_nspm = spec.damping_nspm
        gen = rng if rng is not None else np.random.default_rng(0)
        if spec.stiffness_spread > 0.0:
            self.stiffness_npm *= float(gen.uniform(1 - spec.stiffness_spread, 1 + spec.stiffness_spread))
        if spec.damping_spread > 0.0:
            self.damping_nspm *= float(gen.uniform(1 - spec.damping_spread, 1 + spec.damping_spread))
        self._hesitations = (
            hesitation_windows(
                gen, spec.hesitation_period_s, spec.hesitation_s, spec.start_delay_s, 3600.0
            )
            if spec.intent == "hesitant"
            else []
        )
        self._stops: list[int] = []
        self._cum = np.zeros(1)
        self._gait = self._new_gait()

    def _new_gait(self) -> Gait:
        sp = self.spec
        return Gait(
            sp.speed_mps,
            sp.accel_time_s,
            sp.stop_time_s,
            sp.start_delay_s,
            sp.pause_s,
            self._hesitations,
            sp.hesitation_factor,
            sp.hesitation_ramp_s,
        )

    @property
    def finished(self) -> bool:
        """True once the human stands at the last waypoint."""
        return self._next >= len(self._path)

    def reset(self, board_end_odom: FloatArray, board_axis_odom: FloatArray) -> None:
        """Stand ``reach_m`` beyond the board end, along the board, with a relaxed hand."""
        u = _unit_xy(board_axis_odom, np.array([1.0, 0.0]))
        self._pos = board_end_odom[:2] + self.spec.reach_m * u
        self._vel = np.zeros(2)
        self._next = 0
        self._hand_z = float(board_end_odom[2])
        wp = np.asarray(self.spec.waypoints_m, dtype=float)
        n = len(wp)
        if self.spec.intent == "reversing":  # the same path back to where they stand now
            wp = np.vstack([wp, wp[-2::-1], self._pos[None, :]])
            self._stops = [n - 1, len(wp) - 1]
        elif self.spec.intent == "stop_and_go":
            self._stops = list(range(n))
        else:
            self._stops = [n - 1]
        wp, self._stops = round_corners(
            (float(self._pos[0]), float(self._pos[1])), wp, self._stops, self.spec.turn_radius_m
        )
        self._path = wp
        self._waypoints = [(float(x), float(y)) for x, y in wp]
        legs = np.hypot(*np.diff(wp, axis=0).T) if len(wp) > 1 else np.zeros(0)
        self._cum = np.concatenate([[0.0], np.cumsum(legs)])
        self._gait = self._new_gait()

    def _walk(self, distance_m: float) -> tuple[float, float]:
        """Walk ``distance_m`` along the waypoints; the new position (also kept in ``_pos``)."""
        px, py = self._pos.tolist()
        while distance_m > 0.0 and self._next < len(self._path):
            wx, wy = self._waypoints[self._next]
            gx, gy = wx - px, wy - py
            d = math.sqrt(gx * gx + gy * gy)
            if d <= distance_m:
                px, py = wx, wy
                self._next += 1
                distance_m -= d
            else:
                f = distance_m / d
                px, py = px + gx * f, py + gy * f
                distance_m = 0.0
        self._pos = np.array([px, py])
        return px, py

    def _to_stop(self) -> tuple[int, float]:
        """The next stop's waypoint index and the path distance to it [m] (-1, inf: none)."""
        ahead = [i for i in self._stops if i >= self._next]
        if not ahead or self._next >= len(self._path):
            return -1, math.inf
        i = ahead[0]
        wx, wy = self._waypoints[self._next]
        first = math.hypot(wx - self._pos[0], wy - self._pos[1])
        return i, first + float(self._cum[i] - self._cum[self._next])

    def update(
        self,
        t_s: float,
        dt_s: float,
        board_end_odom: FloatArray,
        board_end_velocity_odom: FloatArray,
        board_axis_odom: FloatArray,
        base_yaw_rad: float,
    ) -> HandState:
        """Hand force from the current stretch, then one step of walking (plain floats: per step)."""
        sp = self.spec
        ex, ey, _ = board_end_odom.tolist()
        px, py = self._pos.tolist()
        ux, uy = px - ex, py - ey
        n = math.hypot(ux, uy)
        if n > 1e-9:
            ux, uy = ux / n, uy / n
        else:
            ux, uy = (float(v) for v in _unit_xy(board_axis_odom, np.array([1.0, 0.0])))
        hx, hy = px - sp.reach_m * ux, py - sp.reach_m * uy
        stretch_m = (hx - ex) * ux + (hy - ey) * uy
        wx, wy = self._vel.tolist()
        bvx, bvy, _ = board_end_velocity_odom.tolist()
        k, c = self.stiffness_npm, self.damping_nspm
        fx = k * (hx - ex) + c * (wx - bvx)
        fy = k * (hy - ey) + c * (wy - bvy)
        f = math.sqrt(fx * fx + fy * fy)
        if f > sp.force_limit_n:
            fx, fy = fx * (sp.force_limit_n / f), fy * (sp.force_limit_n / f)
        sx, sy, sz = self._support.tolist()
        stop_index, to_stop_m = self._to_stop()
        intent = self._gait.intent_speed(t_s, to_stop_m)
        state = HandState(
            force_odom=np.array([fx + sx, fy + sy, sz]),
            torque_odom=np.zeros(3),
            effort_force_odom=np.array([fx, fy, 0.0]),
            hand_position_odom=np.array([hx, hy, self._hand_z]),
            body_position_odom=np.array([px, py]),
            body_yaw_rad=math.atan2(uy, ux),
            intent_speed_mps=intent,
        )
        speed = intent * min(max(1.0 - stretch_m / sp.lag_threshold_m, 0.0), 1.0)
        distance_m = speed * dt_s
        if stop_index >= 0 and stop_index < len(self._path) - 1:
            distance_m = min(distance_m, to_stop_m)  # never walk through a stop point
        nx, ny = self._walk(distance_m)
        if stop_index >= 0 and (
            to_stop_m - distance_m <= 1e-9 or self._gait.stop_done(t_s + dt_s)
        ):
            self._next = max(self._next, stop_index + 1)
            self._gait.arrived(t_s + dt_s, last=stop_index == len(self._path) - 1)
        self._vel = np.array([(nx - px) / dt_s, (ny - py) / dt_s])
        return state


HumanModel = ForceProfileHuman | LeaderHuman


def make_human(
    spec: HumanSpec, board_weight_n: float, rng: np.random.Generator | None = None
) -> HumanModel:
    """The runtime model for ``spec`` (``rng``: the run's generator, for a randomised leader)."""
    if isinstance(spec, ForceProfileSpec):
        return ForceProfileHuman(spec, board_weight_n)
    return LeaderHuman(spec, board_weight_n, rng)


def segments_from_list(
    items: Sequence[Mapping[str, object]], prefix: str = "segments"
) -> tuple[ForceSegment, ...]:
    """Parse a list of segment mappings (a convenience for building profiles in code and tests)."""
    return tuple(ForceSegment.from_mapping(s, f"{prefix}[{i}]") for i, s in enumerate(items))
