"""Frozen, validated parameter dataclasses with the thesis defaults, and their YAML form.

Every field documents its unit. Vectors of six are ordered (x, y, z, rx, ry, rz) in the control frame
(origin at ``grasp``, axes of ``base_link``). Thesis equation numbers are cited where a default comes
from the thesis; where it does not, the comment says where the value comes from.

The YAML form is a nested mapping whose top-level keys are the fields of :class:`ControllerParams`
(``wrench``, ``admittance``, ...). Unknown keys and out-of-range values raise :class:`ParameterError`
naming the dotted key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tempfile
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import yaml

from loadshare.errors import ParameterError
from loadshare.obstacles.registry import obstacle_model_names

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]
Vec6 = tuple[float, float, float, float, float, float]

ObstacleModelName = Literal["thesis", "field"]  # the built-in models (obstacles/registry.py)
ArmCommandMode = Literal["velocity", "position"]


# Physical bounds checked before anything is allocated (issue 13): a value beyond them is a typo.
_MAX_COSTMAP_SIZE_M = 100.0  # [m] rolling window side
_MAX_COSTMAP_RESOLUTION_M = 1.0  # [m/cell]
_MAX_COSTMAP_CELLS = 4_000_000  # [cells] 2000 × 2000: a few layers of this fit in tens of MB
_MAX_COSTMAP_RANGE_M = 100.0  # [m] inflation radius, marking and clearing range
_MAX_INFLATION_CELLS = 1000  # [cells] inflation radius over resolution (its kernel is this²)
_MAX_TIMEOUT_S = 5.0  # [s] input timeouts


# --------------------------------------------------------------------------------------------------
# validation helpers (shared by every dataclass below and by scenario files)
# --------------------------------------------------------------------------------------------------
def _as_floats(name: str, value: object, length: int | None = None) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ParameterError(name, value, f"must be a list of {length or 'some'} numbers")
    if any(isinstance(v, (str, bytes, bool)) for v in value):
        raise ParameterError(name, value, "must contain numbers only (no strings or booleans)")
    try:
        out = tuple(float(v) for v in value)
    except (OverflowError, TypeError, ValueError):
        raise ParameterError(name, value, "must contain numbers only") from None
    if length is not None and len(out) != length:
        raise ParameterError(name, value, f"must have exactly {length} elements, got {len(out)}")
    if not all(math.isfinite(v) for v in out):
        raise ParameterError(name, value, "must be finite (no NaN or Inf)")
    return out


def require_vector(
    name: str,
    value: object,
    length: int,
    *,
    min_value: float | None = None,
    max_value: float | None = None,
    strict_min: bool = False,
) -> tuple[float, ...]:
    """Check that ``value`` is ``length`` finite numbers within bounds; return it as a tuple."""
    out = _as_floats(name, value, length)
    for v in out:
        if min_value is not None and (v <= min_value if strict_min else v < min_value):
            rel = ">" if strict_min else ">="
            raise ParameterError(name, value, f"every element must be {rel} {min_value}")
        if max_value is not None and v > max_value:
            raise ParameterError(name, value, f"every element must be <= {max_value}")
    return out


def require_scalar(
    name: str,
    value: object,
    *,
    min_value: float | None = None,
    max_value: float | None = None,
    strict_min: bool = False,
    strict_max: bool = False,
) -> float:
    """Check that ``value`` is a finite number within bounds; return it as float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "must be a number")
    try:
        v = float(value)
    except OverflowError:
        raise ParameterError(name, value, "must be finite (no NaN or Inf)") from None
    if not math.isfinite(v):
        raise ParameterError(name, value, "must be finite (no NaN or Inf)")
    below = min_value is not None and (v <= min_value if strict_min else v < min_value)
    above = max_value is not None and (v >= max_value if strict_max else v > max_value)
    if below or above:
        if min_value is not None and max_value is not None:
            bound = (
                f"in {'(' if strict_min else '['}{min_value}, "
                f"{max_value}{')' if strict_max else ']'}"
            )
        elif min_value is not None:
            bound = f"{'>' if strict_min else '>='} {min_value}"
        else:
            bound = f"{'<' if strict_max else '<='} {max_value}"
        raise ParameterError(name, value, f"must be {bound}")
    return v


def require_choice(name: str, value: object, choices: Sequence[str]) -> str:
    """Check that ``value`` is one of ``choices``."""
    if value not in choices:
        raise ParameterError(name, value, f"must be one of {', '.join(map(repr, choices))}")
    return str(value)


def require_bool(name: str, value: object) -> bool:
    """Check that ``value`` is a bool (YAML true/false)."""
    if not isinstance(value, bool):
        raise ParameterError(name, value, "must be true or false")
    return value


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


# --------------------------------------------------------------------------------------------------
# declarative fields: unit, bounds, source and description in each field's metadata
# --------------------------------------------------------------------------------------------------
Bound = float | str | None  # a number, the name of another field of the same group, or none


@dataclass(frozen=True)
class ParamInfo:
    """What a parameter field declares about itself (``dataclasses.field(metadata={"param": …})``).

    Attributes:
        unit: SI unit (``-`` dimensionless, ``""`` for a switch or a name).
        doc: one line: what the value means.
        source: the thesis equation or table it comes from (``(6.7)``, ``Table 6.2``) or where
            else the value comes from.
        ge, gt: lower bound, inclusive or exclusive (a number or another field's name).
        le, lt: upper bound, inclusive or exclusive.
        choices: the allowed values of a name or an integer switch (a callable: computed when
            checked, e.g. the registered obstacle models).
        checked: false when the group's own ``__post_init__`` checks the field (a shape the
            generic check cannot express, e.g. a polygon); the bounds are then documentation.
    """

    unit: str
    doc: str
    source: str = ""
    ge: Bound = None
    gt: Bound = None
    le: Bound = None
    lt: Bound = None
    choices: tuple[object, ...] | typing.Callable[[], tuple[object, ...]] | None = None
    checked: bool = True

    def allowed_choices(self) -> tuple[object, ...] | None:
        """The choices, computed if given as a callable."""
        return self.choices() if callable(self.choices) else self.choices


def param(
    default: Any = dataclasses.MISSING,
    unit: str = "",
    doc: str = "",
    *,
    source: str = "",
    ge: Bound = None,
    gt: Bound = None,
    le: Bound = None,
    lt: Bound = None,
    choices: tuple[object, ...] | typing.Callable[[], tuple[object, ...]] | None = None,
    checked: bool = True,
    factory: typing.Callable[[], Any] | None = None,
) -> Any:
    """A dataclass field carrying its :class:`ParamInfo` (checked by :func:`check_fields`)."""
    info = ParamInfo(unit, doc, source, ge, gt, le, lt, choices, checked)
    if factory is not None:
        return field(default_factory=factory, metadata={"param": info})
    return field(default=default, metadata={"param": info})


def param_info(f: dataclasses.Field[Any]) -> ParamInfo | None:
    """The :class:`ParamInfo` of a parameter field (None: not a declared parameter)."""
    info = f.metadata.get("param")
    return info if isinstance(info, ParamInfo) else None


_HINTS: dict[type, dict[str, Any]] = {}


def _hints_of(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _resolve(obj: object, bound: Bound) -> float | None:
    return float(getattr(obj, bound)) if isinstance(bound, str) else bound


def _check_one(obj: object, name: str, value: object, hint: Any, info: ParamInfo) -> object:
    """One field's value checked against its type and declared bounds (the normalised value)."""
    lower = _resolve(obj, info.gt if info.gt is not None else info.ge)
    upper = _resolve(obj, info.lt if info.lt is not None else info.le)
    strict_min, strict_max = info.gt is not None, info.lt is not None
    choices = info.allowed_choices()
    args = typing.get_args(hint)
    if hint is bool:
        return require_bool(name, value)
    if hint == (bool | None):
        return None if value is None else require_bool(name, value)
    if hint is int:
        if choices is not None:
            if value not in choices or isinstance(value, bool) or not isinstance(value, int):
                *head, last = (str(c) for c in choices)
                raise ParameterError(name, value, f"must be {', '.join(head)} or {last}")
        elif (
            isinstance(value, bool)
            or not isinstance(value, int)
            or not ((lower is None or value >= lower) and (upper is None or value <= upper))
        ):
            raise ParameterError(name, value, f"must be an integer in [{info.ge}, {info.le}]")
        return int(value)
    if hint is str and choices is not None:
        return require_choice(name, value, [str(c) for c in choices])
    if typing.get_origin(hint) is tuple and args and all(a is float for a in args):
        return require_vector(
            name, value, len(args), min_value=lower, max_value=upper, strict_min=strict_min
        )
    if hint is float:
        return require_scalar(
            name,
            value,
            min_value=lower,
            max_value=upper,
            strict_min=strict_min,
            strict_max=strict_max,
        )
    raise TypeError(f"{name}: no generic check for a field of type {hint!r}")  # a coding error


def check_fields(obj: object) -> None:
    """Check every declared field of the parameter dataclass ``obj`` against its metadata.

    Fields are checked in declaration order, so a bound naming an earlier field sees its checked
    value; each value is stored back normalised (a tuple of floats, a float). Cross-field rules
    beyond a bound (stability, a grid's cell count) stay in the group's ``__post_init__``.

    Raises:
        ParameterError: the first field out of its type or bounds, naming it, its value and
            what is allowed.
    """
    hints = _hints_of(type(obj))
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        info = param_info(f)
        if info is None or not info.checked:
            continue
        _set(obj, f.name, _check_one(obj, f.name, getattr(obj, f.name), hints[f.name], info))


# --------------------------------------------------------------------------------------------------
# parameter groups
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotParams:
    """Robot description and the arm mount (docs/spec.md §4).

    The shipped URDF is the single source of geometry; the mount fields override its fixed
    ``arm_mount`` joint in both the kinematics and the simulator, so one value moves both.
    """

    urdf_path: str = param(
        "",
        "path",
        "the robot's URDF; empty: the shipped robots/thing.urdf",
        source="docs/spec.md §4",
        checked=False,
    )
    arm_mount_xyz_m: Vec3 = param(
        (0.0, 0.0, 0.30),
        "m",
        "arm_base_link origin in base_link",
        source="not in the thesis (docs/spec.md §4)",
    )
    arm_mount_yaw_rad: float = param(
        math.pi,
        "rad",
        "arm_base_link yaw in base_link",
        source="thesis footnote to (6.6)",
        ge=-2 * math.pi,
        le=2 * math.pi,
    )
    board_length_m: float = param(
        0.9144, "m", "carried board, three feet", source="thesis ch. 7", gt=0.0
    )
    board_mass_kg: float = param(
        2.0, "kg", "carried board's mass", source="assumed (docs/spec.md §4)", ge=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.urdf_path, str):
            raise ParameterError(
                "urdf_path", self.urdf_path, "must be a path string ('' = shipped URDF)"
            )


@dataclass(frozen=True)
class WrenchParams:
    """F/T pipeline (docs/spec.md §5.1): gravity compensation, deadband, low-pass, saturation."""

    payload_mass_kg: float = param(
        2.3, "kg", "mass beyond the sensor", source="Robotiq 3F gripper (docs/spec.md §4)", ge=0.0
    )
    payload_com_m: Vec3 = param(
        (0.0, 0.0, 0.08), "m", "payload centre of mass in the ft_sensor frame"
    )
    gravity_mps2: float = param(9.81, "m/s²", "gravity", ge=0.0)
    deadband_force_n: float = param(
        1.0, "N", "continuous deadband half-width on |F|", source="10 σ of the FT 300 noise", ge=0.0
    )
    deadband_torque_nm: float = param(
        0.1,
        "N·m",
        "continuous deadband half-width on |M|",
        source="10 σ of the FT 300 noise",
        ge=0.0,
    )
    lowpass_cutoff_hz: float = param(
        10.0, "Hz", "first-order low-pass of the wrench; 0 disables it", ge=0.0
    )
    saturation_force_n: float = param(
        300.0, "N", "sensor range per force axis", source="FT 300", gt=0.0
    )
    saturation_torque_nm: float = param(
        30.0, "N·m", "sensor range per torque axis", source="FT 300", gt=0.0
    )
    saturation_fraction: float = param(
        0.95, "-", "a reading beyond this fraction of the range is a fault", gt=0.0, le=1.0
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class VariableAdmittanceParams:
    """Variable base admittance (issue 14, :mod:`loadshare.variable_admittance`): the law and its tank.

    The base damping on x, y, yaw falls from ``damping_base`` (the thesis value) toward
    ``damping_min_fraction`` × that while the partner pulls along the motion, and returns when they brake or
    reverse. The lowering acts below a cutoff per axis (``light_band_time_s``: a low-passed virtual
    actuator on the thesis row, so above it the base has the thesis gains and M_base/D_base is the
    thesis' 5, 10, 25 ms; 0 on an axis: at every frequency, the mass scaled with the damping). An
    energy tank (Ferraguti et al. 2013, 2019) pays for the lowered damping and keeps it passive.
    """

    enabled: bool | None = param(
        None,
        "",
        "true: on; false: the thesis' constant gains; null: on with obstacle.model field, "
        "off with thesis (the thesis reproductions pin the thesis model)",
        source="issue 14",
    )
    damping_min_fraction: Vec3 = param(
        (0.25, 0.25, 0.5),
        "-",
        "floor D_min as a fraction of damping_base on x, y, yaw (1: that axis constant)",
        ge=0.0,
        le=1.0,
    )
    engage_force_n: float = param(
        2.0, "N", "pull along the motion for the full fall (none below half of it)", ge=0.0
    )
    release_force_n: float = param(
        0.5,
        "N",
        "a pull against the motion beyond this restores it (braking); <= engage_force_n",
        ge=0.0,
    )
    power_rate_tolerance_wps: float = param(
        2.0, "W/s", "F·v falling faster than this slows the fall (twice this: holds)", ge=0.0
    )
    power_filter_hz: float = param(
        2.0, "Hz", "first-order low-pass of F·v before its rate is taken", gt=0.0
    )
    fall_time_s: float = param(
        1.5, "s", "time of a full fall D_thesis → D_min (the rate limit down)", gt=0.0
    )
    rise_time_s: float = param(
        0.15, "s", "time of a full return D_min → D_thesis (the rate limit up)", gt=0.0
    )
    level_window_s: float = param(
        0.05, "s", "the damping follows the level's moving average over this", ge=0.0
    )
    fall_window_s: float = param(
        0.6,
        "s",
        "a fall of the level is followed averaged over this longer window (a rise over "
        "level_window_s); <= level_window_s: off",
        ge=0.0,
    )
    min_speed_mps: float = param(0.05, "m/s", "below this base speed the damping returns", ge=0.0)
    light_band_time_s: Vec3 = param(
        (0.12, 0.32, 0.32),
        "s",
        "on x, y, yaw the lowered damping acts through a first-order low-pass of this time "
        "constant τ (cutoff 1/(2π τ): 1.3, 0.5, 0.5 Hz); above the cutoff the base row has the "
        "thesis gains; 0: at every frequency",
        ge=0.0,
    )
    obstacle_force_n: float = param(
        0.5,
        "N",
        "an obstacle force (|F_obs| planar, or |τ_obs|/0.5 m) above this restores the damping",
        ge=0.0,
    )
    obstacle_clearance_m: float = param(
        0.35,
        "m",
        "a clearance (field model: base and board to the remembered points) below this "
        "restores it too",
        ge=0.0,
    )
    obstacle_band_m: float = param(
        0.3,
        "m",
        "over this band above obstacle_clearance_m the lightness is taken back gradually "
        "(0: a step)",
        ge=0.0,
    )
    tank_initial_j: float = param(
        2.0, "J", "energy in the tank at the start; <= tank_max_j", ge=0.0
    )
    tank_max_j: float = param(5.0, "J", "tank capacity (harvest beyond it is dissipated)", ge=0.0)
    tank_min_j: float = param(
        0.1, "J", "below this the damping may not fall; <= tank_max_j", ge=0.0
    )
    harvest_fraction: float = param(
        0.9, "-", "σ: share of the thesis damper's dissipation stored in the tank", ge=0.0
    )
    push_engage_force_n: float = param(
        2.0, "N", "push toward the base (−F_ext x) that engages the yaw-stability rail", ge=0.0
    )
    push_release_force_n: float = param(
        0.5, "N", "the rail releases when the push falls below this; <= push_engage_force_n", ge=0.0
    )
    push_lateral_stiffness_npm: float = param(
        300.0, "N/m", "k_lat: spring to the rail line (0: no rail)", ge=0.0
    )
    push_yaw_stiffness_nmprad: float = param(
        300.0, "N·m/rad", "k_ψ: spring to the rail heading", ge=0.0
    )
    push_lateral_damping_nspm: float = param(
        150.0, "N·s/m", "base y damping while on the rail", gt=0.0
    )
    push_yaw_damping_nmsprad: float = param(
        100.0, "N·m·s/rad", "base yaw damping while on the rail", gt=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if self.release_force_n > self.engage_force_n:
            raise ParameterError(
                "release_force_n",
                self.release_force_n,
                f"must be <= engage_force_n ({self.engage_force_n})",
            )
        for name in ("tank_initial_j", "tank_min_j"):
            if getattr(self, name) > self.tank_max_j:
                raise ParameterError(
                    name, getattr(self, name), f"must be <= tank_max_j ({self.tank_max_j})"
                )
        if self.push_release_force_n > self.push_engage_force_n:
            raise ParameterError(
                "push_release_force_n",
                self.push_release_force_n,
                f"must be <= push_engage_force_n ({self.push_engage_force_n})",
            )


@dataclass(frozen=True)
class AdmittanceParams:
    """Two-mass admittance (thesis 6.3–6.12), 6×6 diagonal matrices given by their diagonals.

    Damping is given directly, never as a damping ratio. Only rows x, y, rz of (6.3) drive the base.
    """

    mass_ee: Vec6 = param(
        (1.0, 1.0, 1.0, 1.0, 1.0, 1.0), "kg, kg·m²", "M_ee: virtual EE mass", source="(6.7)", gt=0.0
    )
    damping_ee: Vec6 = param(
        (8.0, 8.0, 8.0, 20.0, 20.0, 8.0),
        "N·s/m, N·m·s/rad",
        "D_ee: virtual EE damping",
        source="(6.8)",
        ge=0.0,
    )
    mass_base: Vec6 = param(
        (0.1, 0.1, 10.0, 10.0, 10.0, 0.1),
        "kg, kg·m²",
        "M_base: virtual base mass",
        source="(6.9)",
        gt=0.0,
    )
    damping_base: Vec6 = param(
        (20.0, 10.0, 0.0, 0.0, 0.0, 4.0),
        "N·s/m, N·m·s/rad",
        "D_base: virtual base damping",
        source="(6.10)",
        ge=0.0,
    )
    damping_coupling: Vec6 = param(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        "N·s/m, N·m·s/rad",
        "D: damping between EE and base",
        source="(6.11)",
        ge=0.0,
    )
    stiffness: Vec6 = param(
        (150.0, 150.0, 500.0, 500.0, 500.0, 100.0),
        "N/m, N·m/rad",
        "K: spring between EE and base",
        source="(6.12)",
        ge=0.0,
    )
    eq_position_arm_base_m: Vec3 = param(
        (-1.0, 0.0, 0.5),
        "m",
        "X_eq position in arm_base_link (= (1, 0, 0.8) in base_link)",
        source="(6.6)",
    )
    # The grasp frame's x axis runs along the board toward the human, z up: identity holds the
    # board horizontal and pointing forward. (The thesis' (0, 0, 0.7071, 0.7071) is the same pose in
    # its tool convention.)
    eq_quat_base_xyzw: Vec4 = param(
        (0.0, 0.0, 0.0, 1.0),
        "-",
        "X_eq orientation of the grasp in base_link axes, unit "
        "quaternion (x, y, z, w): board horizontal, pointing forward",
        source="(6.6)",
    )
    dt_min_s: float = param(
        1e-4, "s", "measured dt below this is clamped up (and reported)", gt=0.0
    )
    dt_max_s: float = param(
        0.05, "s", "measured dt above this is clamped down (reported as overrun)", ge="dt_min_s"
    )
    # variable base damping and its energy tank (issue 14); off for the thesis model by default
    variable: VariableAdmittanceParams = field(default_factory=VariableAdmittanceParams)

    def __post_init__(self) -> None:
        check_fields(self)
        q = self.eq_quat_base_xyzw
        n = math.sqrt(sum(v * v for v in q))
        if abs(n - 1.0) > 1e-3:
            raise ParameterError(
                "eq_quat_base_xyzw",
                self.eq_quat_base_xyzw,
                f"must be a unit quaternion (x, y, z, w), norm is {n:.6f}",
            )
        _set(self, "eq_quat_base_xyzw", tuple(v / n for v in q))
        for i, axis in enumerate(("x", "y", "z", "rx", "ry", "rz")):
            if self.damping_ee[i] + self.damping_coupling[i] <= 0.0 and self.stiffness[i] <= 0.0:
                raise ParameterError(
                    "damping_ee",
                    self.damping_ee,
                    f"axis {axis}: damping_ee + damping_coupling must be > 0 when stiffness is 0",
                )
        if not isinstance(self.variable, VariableAdmittanceParams):
            raise ParameterError("variable", self.variable, "must be a variable-admittance group")


@dataclass(frozen=True)
class CostmapParams:
    """Thesis-mode local costmap with ROS costmap_2d semantics (Table 6.2, docs/spec.md §5.3)."""

    width_m: float = param(
        3.0, "m", "rolling window width", source="Table 6.2", gt=0.0, le=_MAX_COSTMAP_SIZE_M
    )
    height_m: float = param(
        3.0, "m", "rolling window height", source="Table 6.2", gt=0.0, le=_MAX_COSTMAP_SIZE_M
    )
    resolution_m: float = param(
        0.03, "m/cell", "cell size", source="Table 6.2", gt=0.0, le=_MAX_COSTMAP_RESOLUTION_M
    )
    footprint_m: tuple[Vec2, ...] = param(
        ((0.48, 0.40), (-0.48, 0.40), (-0.48, -0.40), (0.48, -0.40)),
        "m",
        "footprint polygon in base_link, counter-clockwise: the Ridgeback's 0.96 × 0.80 m "
        "rectangle (at least 3 points)",
        source="Table 6.2",
        checked=False,
    )
    footprint_padding_m: float = param(
        0.0, "m", "costmap_2d footprint_padding", source="ROS would default it to 0.01", ge=0.0, le=0.5
    )
    cost_scaling_factor: float = param(
        10.0, "1/m", "inflation layer's exponential decay", source="Table 6.2", gt=0.0
    )
    inflation_radius_m: float = param(
        2.0, "m", "inflation layer radius", source="Table 6.2", ge=0.0, le=_MAX_COSTMAP_RANGE_M
    )
    obstacle_range_m: float = param(
        2.5, "m", "marking range", source="costmap_2d default", ge=0.0, le=_MAX_COSTMAP_RANGE_M
    )
    raytrace_range_m: float = param(
        3.0, "m", "clearing range", source="costmap_2d default", ge=0.0, le=_MAX_COSTMAP_RANGE_M
    )
    inf_is_valid: bool = param(
        False,
        "",
        "obstacle layer inf_is_valid: +Inf beams (no return) become range_max − 0.0001 "
        "and clear; false: they are dropped",
        source="costmap_2d default",
    )
    footprint_clearing_enabled: bool = param(
        True, "", "obstacle layer clears the cells under the footprint", source="costmap_2d default"
    )
    map_latency_cycles: int = param(
        1,
        "cycles",
        "when a scan's map is read: 1 = from the next cycle on (the update runs beside "
        "the cycle, docs/costmap.md); 0 = in the scan's own cycle",
        source="costmap_2d's own update thread (Table 6.2: 60 Hz)",
        choices=(0, 1),
    )
    update_thread: bool = param(
        True,
        "",
        "with map_latency_cycles 1: run the update in the "
        "map-update thread (false: inline; the same numbers to the bit)",
    )

    def __post_init__(self) -> None:
        check_fields(self)
        # Checked before anything is allocated: the grid's cell count, and the inflation kernel's.
        cells = (self.width_m / self.resolution_m) * (self.height_m / self.resolution_m)
        if cells > _MAX_COSTMAP_CELLS:
            raise ParameterError(
                "resolution_m",
                self.resolution_m,
                f"a {self.width_m:g} × {self.height_m:g} m window at this resolution has "
                f"{cells:.3g} cells: at most {_MAX_COSTMAP_CELLS:.0e} (coarser cells or a smaller "
                "window)",
            )
        fp = self.footprint_m
        if isinstance(fp, (str, bytes)) or not isinstance(fp, Sequence) or len(fp) < 3:
            raise ParameterError("footprint_m", fp, "must be a list of at least 3 [x, y] points")
        _set(self, "footprint_m", tuple(tuple(_as_floats("footprint_m", p, 2)) for p in fp))
        if self.inflation_radius_m / self.resolution_m > _MAX_INFLATION_CELLS:
            raise ParameterError(
                "inflation_radius_m",
                self.inflation_radius_m,
                f"must be at most {_MAX_INFLATION_CELLS} cells of resolution_m "
                f"({_MAX_INFLATION_CELLS * self.resolution_m:g} m)",
            )


@dataclass(frozen=True)
class ObstacleParams:
    """Obstacle force (thesis 6.1, docs/spec.md §5.4) and the choice of obstacle model."""

    model: str = param(
        "field",
        "",
        "obstacle model: field (footprint-aware field, docs/field.md), thesis "
        "(F_obs = −k_obs ∇U, (6.1)) or a registered model's name",
        source="the thesis experiments' scenario files pin thesis",
        choices=obstacle_model_names,
    )
    # Not in the thesis: calibrated so that the `frontal` pull stops with about 0.12 m clearance.
    k_obs: float = param(
        0.016,
        "N per (cost unit/m)",
        "F_obs = −k_obs ∇U with U the 0–100 published cost",
        source="(6.1); calibrated on frontal (docs/calibration.md)",
        ge=0.0,
    )
    enabled: bool = param(True, "", "false: F_obs = 0 (shows that the contact detector can fail)")
    scan_ingest: str = param(
        "in_cycle",
        "",
        "when a cycle's new scans reach the obstacle model and the safety layer: in_cycle (before "
        "that cycle's commands) or after_commands (after them, by Controller.ingest_pending or "
        "at the start of the next step: a scan acts one control period later, and a cycle that "
        "brings one sends its commands without its cost; docs/ros.md) or worker (as "
        "after_commands, the same results, with Controller.ingest_pending handing the scans to a "
        "background thread that the next step waits for)",
        source="not in the thesis (issue 16)",
        choices=("in_cycle", "after_commands", "worker"),
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class IKParams:
    """Task-priority IK (thesis 6.17–6.23, docs/spec.md §5.5)."""

    dls_damping: float = param(
        0.05, "-", "damped-least-squares λ, applied smoothly near singularities", ge=0.0
    )
    dls_threshold: float = param(
        0.1, "-", "smallest singular value below which damping rises", ge=0.0
    )
    ee_position_gain: float = param(
        5.0, "1/s", "closed-loop correction of the EE pose toward the virtual one", ge=0.0
    )
    limit_avoidance_gain: float = param(
        1.0, "1/s", "null-space push away from joint position limits", ge=0.0
    )
    limit_margin_rad: float = param(
        0.2, "rad", "distance to a joint limit where avoidance starts", ge=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class LimitsParams:
    """Limits of the Ridgeback and the UR10 (docs/spec.md §4) applied to every command."""

    # Upper bounds: physical envelopes of a mobile manipulator of this class, not only "positive":
    # beyond them a value is a typo (1e300 m/s), not a robot.
    base_speed_mps: float = param(
        1.1, "m/s", "base linear speed", source="Ridgeback", gt=0.0, le=5.0
    )
    base_yaw_rate_radps: float = param(
        2.0, "rad/s", "base yaw rate", source="Ridgeback", gt=0.0, le=2.0 * math.pi
    )
    base_accel_mps2: float = param(
        2.5, "m/s²", "base linear acceleration", source="Ridgeback", gt=0.0, le=20.0
    )
    base_yaw_accel_radps2: float = param(
        1.0, "rad/s²", "base yaw acceleration", source="Ridgeback", gt=0.0, le=50.0
    )
    joint_speed_radps: Vec6 = param(
        (2.09, 2.09, 3.14, 3.14, 3.14, 3.14),
        "rad/s",
        "arm joint speeds",
        source="UR10 (CB3)",
        gt=0.0,
        le=4.0 * math.pi,
    )
    joint_accel_radps2: Vec6 = param(
        (15.0, 15.0, 15.0, 25.0, 25.0, 25.0),
        "rad/s²",
        "arm joint accelerations",
        source="UR driver defaults",
        gt=0.0,
        le=200.0,
    )
    # two turns either way: beyond any revolute joint's range
    joint_lower_rad: Vec6 = param(
        (-2 * math.pi,) * 6,
        "rad",
        "arm joint lower limits; each < joint_upper_rad",
        source="UR10",
        ge=-4.0 * math.pi,
    )
    joint_upper_rad: Vec6 = param(
        (2 * math.pi,) * 6, "rad", "arm joint upper limits", source="UR10", le=4.0 * math.pi
    )
    tool_speed_mps: float = param(1.0, "m/s", "tool speed", source="UR10", gt=0.0, le=5.0)

    def __post_init__(self) -> None:
        check_fields(self)
        if any(a >= b for a, b in zip(self.joint_lower_rad, self.joint_upper_rad, strict=True)):
            raise ParameterError(
                "joint_lower_rad", self.joint_lower_rad, "every element must be < joint_upper_rad"
            )


@dataclass(frozen=True)
class WatchdogParams:
    """Input timeouts: an input older than its timeout stops the robot and raises a stale-input fault."""

    # a watchdog that waits longer than its upper bound is no watchdog
    wrench_timeout_s: float = param(
        0.05,
        "s",
        "wrench timeout",
        source="five periods of the 100 Hz FT 300",
        gt=0.0,
        le=_MAX_TIMEOUT_S,
    )
    scan_timeout_s: float = param(
        0.125,
        "s",
        "scan timeout",
        source="five periods of the 40 Hz UST-10LX",
        gt=0.0,
        le=_MAX_TIMEOUT_S,
    )
    odometry_timeout_s: float = param(
        0.1,
        "s",
        "odometry timeout",
        source="five periods of the 50 Hz Ridgeback odometry",
        gt=0.0,
        le=_MAX_TIMEOUT_S,
    )
    joints_timeout_s: float = param(
        0.05,
        "s",
        "joint-state timeout",
        source="several periods of the 125 Hz UR joint states",
        gt=0.0,
        le=_MAX_TIMEOUT_S,
    )
    future_tolerance_s: float = param(
        0.01, "s", "a stamp further in the future than this is invalid", gt=0.0, le=1.0
    )
    max_odometry_position_m: float = param(
        1.0e4,
        "m",
        "|x|, |y| of odometry beyond this are invalid: the costmap works in float32 "
        "(1 mm at 10 km)",
        gt=0.0,
        le=1.0e5,
    )
    joint_range_margin_rad: float = param(
        0.1,
        "rad",
        "a measured joint position beyond its limit by more than this is invalid",
        source="UR10 encoders",
        gt=0.0,
        le=1.0,
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SafetyParams:
    """Hard safety layer (issue 5, docs/safety.md): braking filter on the base twist, bounds.

    The filter limits the speed toward every obstacle point so that the base, braking at
    ``decel_mps2`` and ``yaw_decel_radps2`` (never more than :class:`LimitsParams` allows) after
    ``delay_s``, stops before the clearance ``d_stop_m``. Off, it passes the twist through.
    """

    enabled: bool = param(
        True,
        "",
        "false: no filter (reproduces the thesis exactly)",
        source="not in the thesis (issue 5)",
    )
    d_stop_m: float = param(
        0.05, "m", "footprint clearance at which the base must have stopped", ge=0.0
    )
    decel_mps2: float = param(
        2.5, "m/s²", "linear braking assumed", source="Ridgeback limit", gt=0.0
    )
    yaw_decel_radps2: float = param(
        1.0, "rad/s²", "yaw braking assumed", source="Ridgeback limit", gt=0.0
    )
    delay_s: float = param(
        0.01, "s", "delay before braking starts: one 100 Hz period (dt if longer)", ge=0.0
    )
    yaw_budget_fraction: float = param(
        0.5, "-", "share of a point's spare braking budget given to yaw", gt=0, lt=1
    )
    yaw_weight_m: float = param(
        0.5, "m", "filter metric: 1 rad/s of yaw change costs like this in m/s", gt=0.0
    )
    max_penetration_m: float = param(
        0.10, "m", "points deeper inside the footprint are ignored", ge=0.0
    )
    stop_speed_mps: float = param(
        0.005, "m/s", "filtered speed below which the base counts as stopped", ge=0.0
    )
    max_ee_offset_m: float = param(
        0.20, "m", "bound on |X_error| position (arm workspace around X_eq)", gt=0.0
    )
    max_ee_angle_rad: float = param(
        0.8, "rad", "bound on the X_error rotation angle", gt=0.0, le=math.pi
    )
    # anti-windup (issue 12): the admittance's virtual base twist is held within these of the
    # executed command (back-calculation), so it cannot run ahead behind the filter and the limits
    windup_bound_mps: float = param(
        0.05, "m/s", "largest planar virtual-minus-executed base speed", source="issue 12", ge=0.0
    )
    windup_bound_radps: float = param(
        0.10, "rad/s", "largest virtual-minus-executed yaw rate", source="issue 12", ge=0.0
    )
    novelty_margin_m: float = param(
        0.06,
        "m",
        "a fresh scan's smoothed hit enters the filter at once only where the fused "
        "obstacle memory does not already explain its beam to within this margin",
        source="issue 12",
        ge=0.0,
    )
    cover_board_and_arm: bool = param(
        True,
        "",
        "cover the carried board and the arm (planar rectangles, obstacles as vertical "
        "prisms); the partner's surroundings are masked",
        source="issue 12",
    )
    arm_half_width_m: float = param(
        0.10, "m", "half width of the rectangle from the arm mount to the grasp", ge=0.0
    )

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class FieldParams:
    """Footprint-aware obstacle field (``obstacle.model: field``, issue 6; see docs/field.md).

    The potential of a clearance d is U(d) = F0·d0/(p+1)·(1 − d/d0)^(p+1) for 0 ≤ d < d0 (zero,
    with zero slope, at d0; linear beyond contact), averaged over the points with tapered soft-min
    weights exp(−d/τ). The group also holds the obstacle memory, the human mask and the direction
    proposal.
    """

    influence_m: float = param(
        0.25, "m", "d0: clearance where the potential and its slope reach zero", gt=0.0
    )
    contact_force_n: float = param(
        20.0, "N", "F0: barrier force at zero clearance (held beyond contact)", gt=0.0
    )
    barrier_exponent: float = param(2.0, "-", "p: the force is F0·(1 − d/d0)^p", ge=1.0, le=8.0)
    temperature_m: float = param(
        0.14, "m", "τ of the soft-min weights exp(−d/τ) blending the points", gt=0.0
    )
    ignore_inside_m: float = param(
        0.10, "m", "points deeper inside a footprint than this are self-returns", ge=0.0
    )
    include_board: bool = param(
        True, "", "add the carried board's rectangle (from grasp along the board)"
    )
    board_width_m: float = param(
        0.10, "m", "board section across its length", source="docs/spec.md §4", gt=0.0
    )
    select_margin_m: float = param(
        0.15, "m", "points kept at update() beyond the field's reach (motion per scan)", ge=0.0
    )
    lowpass_cutoff_hz: float = param(
        5.0, "Hz", "first-order low-pass of the output wrench; 0 disables it", ge=0.0
    )
    rate_limit_force_nps: float = param(
        200.0, "N/s", "slew limit of fx and fy; 0 disables it", ge=0.0
    )
    rate_limit_torque_nmps: float = param(
        100.0, "N·m/s", "slew limit of tau_z; 0 disables it", ge=0.0
    )
    memory_resolution_m: float = param(
        0.05, "m", "cell size of the odom-frame obstacle memory", gt=0.0
    )
    memory_window_m: float = param(
        8.0, "m", "side of the square memory window kept around the robot", gt=0.0
    )
    memory_decay_s: float = param(
        20.0, "s", "confidence time constant of a cell not hit again", gt=0.0
    )
    memory_min_confidence: float = param(
        0.05, "-", "cells whose confidence falls below are forgotten", gt=0.0, le=1.0
    )
    memory_fade_m: float = param(
        0.25, "m", "a cell of confidence c counts as (1 − c)·fade farther away", ge=0.0
    )
    free_memory_s: float = param(
        30.0, "s", "space seen free becomes unknown again after this", gt=0.0
    )
    point_smoothing: float = param(
        0.1, "-", "smallest weight of a new scan in a cell's running mean point", gt=0.0, le=1.0
    )
    clear_margin_m: float = param(
        0.03, "m", "beams reaching this far beyond a cell's point see through it", ge=0.0
    )
    mark_range_m: float = param(4.0, "m", "hits farther than this do not mark", gt=0.0)
    beam_window: int = param(
        4, "beams", "half-width of the edge-preserving range smoothing; 0 disables it", ge=0, le=50
    )
    beam_edge_m: float = param(
        0.12, "m", "neighbouring beams differing more in range are not averaged", ge=0.0
    )
    # per-beam temporal fusion of each LIDAR's scans before the memory and the safety layer see
    # them (safety/scan_points.py ScanFusion, issue 12): an innovation within the gate is fused
    fusion_gate_m: float = param(
        0.05, "m", "largest innovation fused; 0 disables the fusion", ge=0.0
    )
    fusion_alpha: float = param(0.25, "-", "gain toward a longer range", gt=0.0, le=1.0)
    fusion_alpha_close: float = param(
        0.5, "-", "gain toward a shorter range (less lag when approached)", gt=0.0, le=1.0
    )
    known_resolution_m: float = param(0.10, "m", "cell size of the seen/unknown grid", gt=0.0)
    known_range_m: float = param(
        2.5, "m", "cells within this range of a LIDAR are marked seen", gt=0.0
    )
    unknown_speed_mps: float = param(
        0.15,
        "m/s",
        "speed cap for motion toward unknown space: not seen for free_memory_s (or never)",
        gt=0.0,
    )
    never_seen_speed_mps: float = param(
        0.15,
        "m/s",
        "speed cap for motion toward space no LIDAR has ever seen since the start or a reset "
        "(behind a robot without a rear LIDAR); obstacles there can only be found by touching "
        "them",
        gt=0.0,
    )
    unknown_lookahead_m: float = param(
        0.6, "m", "depth ahead of the footprint checked for unknown space", ge=0.0
    )
    human_offset_m: float = param(
        0.35, "m", "human body centre beyond board_end, along the board", ge=0.0
    )
    human_mask_radius_m: float = param(
        0.45, "m", "obstacle points this close to the human are dropped", gt=0.0
    )
    direction_enabled: bool = param(
        True, "", "propose a side when the pull runs straight into a face"
    )
    min_pull_n: float = param(2.0, "N", "weaker planar pulls propose nothing", ge=0.0)
    pull_filter_s: float = param(0.3, "s", "time constant of the low-passed pull direction", gt=0.0)
    engage_distance_m: float = param(
        0.5, "m", "an obstacle this close ahead of the front engages", ge=0.0
    )
    stall_speed_mps: float = param(
        0.05, "m/s", "... and the base has slowed below this along the pull", ge=0.0
    )
    face_angle_on_rad: float = param(
        0.44,
        "rad",
        "engage when pull and face normal are within this (25°)",
        ge=0.0,
        le=math.pi / 2,
    )
    face_angle_off_rad: float = param(
        0.70,
        "rad",
        "release when they are farther apart than this (40°)",
        ge="face_angle_on_rad",
        le=math.pi / 2,
    )
    gap_margin_m: float = param(
        0.025, "m", "free width needed on each side of the footprint", ge=0.0
    )
    max_shift_m: float = param(3.0, "m", "largest sideways detour considered", gt=0.0)
    lookahead_m: float = param(1.0, "m", "depth ahead in which a shifted path must be free", gt=0.0)
    tangential_gain: float = param(0.5, "-", "tangential force per newton of pull", ge=0.0)
    tangential_max_n: float = param(4.0, "N", "largest tangential force", ge=0.0)
    shift_gain_npm: float = param(
        30.0, "N/m", "tangential force per metre of shift still to go", ge=0.0
    )
    tangential_rate_nps: float = param(8.0, "N/s", "ramp of the tangential force", ge=0.0)
    switch_margin_m: float = param(
        0.3, "m", "the other side must be nearer by this to switch to it", ge=0.0
    )
    hold_s: float = param(
        1.0, "s", "a choice is kept this long after the face is no longer ahead", ge=0.0
    )
    blocked_confirm_s: float = param(0.5, "s", "no free side for this long reports blocked", ge=0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.known_resolution_m < self.memory_resolution_m:
            raise ParameterError(
                "known_resolution_m",
                self.known_resolution_m,
                f"must be >= memory_resolution_m ({self.memory_resolution_m})",
            )
        if self.memory_window_m < 4.0 * self.memory_resolution_m:
            raise ParameterError(
                "memory_window_m",
                self.memory_window_m,
                f"must be >= 4 cells ({4.0 * self.memory_resolution_m} m)",
            )
        # Checked before the memory's grids are allocated (issue 13).
        cells = (self.memory_window_m / self.memory_resolution_m) ** 2
        if cells > _MAX_COSTMAP_CELLS:
            raise ParameterError(
                "memory_window_m",
                self.memory_window_m,
                f"{cells:.3g} cells of memory_resolution_m: at most {_MAX_COSTMAP_CELLS:.0e}",
            )
        if self.known_range_m > self.memory_window_m:
            raise ParameterError(
                "known_range_m",
                self.known_range_m,
                f"must be <= memory_window_m ({self.memory_window_m} m)",
            )


@dataclass(frozen=True)
class ControllerParams:
    """Every parameter of one controller, grouped as in the YAML file."""

    rate_hz: float = param(
        100.0, "Hz", "nominal control rate", source="the thesis' FT rate", ge=1.0, le=2000.0
    )
    robot: RobotParams = field(default_factory=RobotParams)
    wrench: WrenchParams = field(default_factory=WrenchParams)
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    costmap: CostmapParams = field(default_factory=CostmapParams)
    obstacle: ObstacleParams = field(default_factory=ObstacleParams)
    ik: IKParams = field(default_factory=IKParams)
    limits: LimitsParams = field(default_factory=LimitsParams)
    watchdog: WatchdogParams = field(default_factory=WatchdogParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    field_model: FieldParams = field(default_factory=FieldParams)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def dt_s(self) -> float:
        """Nominal control period [s]."""
        return 1.0 / self.rate_hz


# --------------------------------------------------------------------------------------------------
# dict / YAML form
# --------------------------------------------------------------------------------------------------
T = TypeVar("T")


_MAX_PLAUSIBLE = 1.0e6  # no value of this controller, in SI units, is anywhere near this


def _require_plausible(name: str, value: object) -> None:
    """Refuse a number (or a number in a list) beyond ±1e6: a typo (1e300), not a parameter.

    Every group's own bounds are tighter where they are physical (speeds, sizes, timeouts); this
    is the floor under all of them, so no file can hand an absurd number to a computation.
    """
    items = value if isinstance(value, (list, tuple)) else [value]
    for v in items:
        if isinstance(v, (list, tuple)):
            _require_plausible(name, v)
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue  # the dataclass's own check names what is wrong
        try:
            f = float(v)
        except OverflowError:
            f = math.inf  # a Python int beyond the float range
        else:
            if not math.isfinite(f):
                continue  # NaN and Inf: the dataclass's own check says "must be finite"
        if abs(f) > _MAX_PLAUSIBLE:
            raise ParameterError(name, value, f"every number must be within ±{_MAX_PLAUSIBLE:g}")


def from_dict(cls: type[T], data: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build the dataclass ``cls`` from a (nested) mapping, rejecting unknown keys.

    Raises:
        ParameterError: naming the dotted key, the value and what is allowed.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ParameterError(prefix or cls.__name__, data, "must be a mapping of keys to values")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if key not in fields:
            raise ParameterError(dotted, value, f"unknown key; allowed keys: {', '.join(fields)}")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            kwargs[key] = from_dict(hint, value, dotted)  # type: ignore[arg-type]
        else:
            _require_plausible(dotted, value)
            kwargs[key] = value
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise (exc.with_prefix(prefix) if prefix else exc) from None


def to_dict(obj: object) -> dict[str, Any]:
    """The nested plain-Python form of a parameter dataclass (tuples become lists)."""

    def plain(v: object) -> object:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    out = plain(obj)
    assert isinstance(out, dict)
    return out


class _NumberLoader(yaml.SafeLoader):
    """YAML's safe loader that also reads ``1e6`` and ``-2E-3`` as floats.

    YAML 1.1 (PyYAML) wants a dot in a float's mantissa, so an unquoted ``1e6`` would be the string
    "1e6"; every number a person writes in exponent form is meant as a number.
    """


_NumberLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_yaml_text(text: str) -> Any:
    """Parse YAML like ``yaml.safe_load``, with exponent-form numbers (``1e6``) read as floats."""
    return yaml.load(text, Loader=_NumberLoader)


def read_yaml_file(path: str | os.PathLike[str], label: str = "params file") -> Any:
    """The parsed YAML content of ``path``.

    Raises:
        ParameterError: unreadable file or invalid YAML, naming ``label`` and the path.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ParameterError(label, str(p), f"must be a readable file ({exc.strerror})") from None
    try:
        return load_yaml_text(text)
    except yaml.YAMLError as exc:
        raise ParameterError(
            label, str(p), f"must be valid YAML ({str(exc).splitlines()[0]})"
        ) from None


def load_params(path: str | os.PathLike[str]) -> ControllerParams:
    """Read a :class:`ControllerParams` from a YAML file (missing keys keep the thesis defaults)."""
    return from_dict(ControllerParams, read_yaml_file(path))


def save_params(params: ControllerParams, path: str | os.PathLike[str]) -> None:
    """Write ``params`` as YAML, atomically (temporary file, then rename)."""
    write_text_atomic(Path(path), yaml.safe_dump(to_dict(params), sort_keys=False))


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a written result is an ordinary readable file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
