"""Validation helpers for scenario files: mappings with known keys, names, ranges, lists of points.

Every failure raises :class:`~loadshare.errors.ParameterError` naming the dotted key (for example
``world.obstacles[2].shape``), the offending value and what is allowed. The numeric checks reuse the
``require_*`` helpers of :mod:`loadshare.params`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from loadshare.errors import ParameterError
from loadshare.params import require_scalar, require_vector


def key(prefix: str, name: str) -> str:
    """The dotted key ``prefix.name`` (just ``name`` at the top level)."""
    return f"{prefix}.{name}" if prefix else name


def require_mapping(
    name: str,
    value: object,
    *,
    required: Sequence[str] = (),
    optional: Sequence[str] = (),
) -> dict[str, Any]:
    """Check that ``value`` is a mapping whose keys are ``required`` plus some of ``optional``.

    Returns:
        A plain dict copy of the mapping.
    """
    if not isinstance(value, Mapping):
        raise ParameterError(name or "scenario", value, "must be a mapping of keys to values")
    allowed = (*required, *optional)
    for k in value:
        if k not in allowed:
            raise ParameterError(
                key(name, str(k)), value[k], f"unknown key; allowed keys: {', '.join(allowed)}"
            )
    for k in required:
        if k not in value:
            raise ParameterError(key(name, k), None, "is required")
    return dict(value)


def require_list(name: str, value: object, *, min_length: int = 0) -> list[Any]:
    """Check that ``value`` is a YAML list with at least ``min_length`` items."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ParameterError(name, value, "must be a list")
    if len(value) < min_length:
        raise ParameterError(name, value, f"must have at least {min_length} item(s)")
    return list(value)


def require_text(name: str, value: object, *, allow_empty: bool = False) -> str:
    """Check that ``value`` is a single-line string."""
    if not isinstance(value, str) or (not allow_empty and not value.strip()):
        raise ParameterError(name, value, "must be a non-empty string")
    if "\n" in value.strip():
        raise ParameterError(name, value, "must be a single line")
    return value.strip()


def require_interval(name: str, value: object) -> tuple[float, float]:
    """Check that ``value`` is ``[low, high]`` with ``low < high``."""
    lo, hi = require_vector(name, value, 2)
    if not lo < hi:
        raise ParameterError(name, value, "must be [low, high] with low < high")
    return lo, hi


def require_points(
    name: str, value: object, *, min_length: int = 1
) -> tuple[tuple[float, float], ...]:
    """Check that ``value`` is a list of ``[x, y]`` points."""
    items = require_list(name, value, min_length=min_length)
    return tuple(tuple(require_vector(f"{name}[{i}]", p, 2)) for i, p in enumerate(items))  # type: ignore[misc]


def positive(name: str, value: object) -> float:
    """A finite number > 0."""
    return require_scalar(name, value, min_value=0.0, strict_min=True)


def non_negative(name: str, value: object) -> float:
    """A finite number >= 0."""
    return require_scalar(name, value, min_value=0.0)
