"""The hard safety layer (issue 5, docs/safety.md): braking filter, command limits, parameter checks.

- :class:`SafetyFilter` — footprint-aware filter on the base twist: the base can always brake before
  ``d_stop`` of every obstacle point, rotation included (:mod:`loadshare.safety.filter`).
- :class:`CommandLimiter` and the functions of :mod:`loadshare.safety.limits` — direction-preserving
  speed and acceleration limits of base and arm, the controlled stop, the EE workspace bound.
- :func:`require_stable` / :class:`ParameterRamp` — discrete-time stability of a parameter set at its
  rate, and never-jumping runtime parameter changes (:mod:`loadshare.safety.param_check`).
"""

from __future__ import annotations

from loadshare.safety.filter import BodyRectangle, SafetyFilter, SafetyResult
from loadshare.safety.limits import (
    BoundedOffset,
    CommandLimiter,
    LimitedCommand,
    LimitedVector,
    bound_ee_offset,
    controlled_stop_joints,
    controlled_stop_twist,
    joint_targets,
    limit_base_twist,
    limit_joint_velocities,
)
from loadshare.safety.param_check import (
    ParameterRamp,
    StabilityReport,
    admittance_stability,
    require_stable,
)

__all__ = [
    "BodyRectangle",
    "BoundedOffset",
    "CommandLimiter",
    "LimitedCommand",
    "LimitedVector",
    "ParameterRamp",
    "SafetyFilter",
    "SafetyResult",
    "StabilityReport",
    "admittance_stability",
    "bound_ee_offset",
    "controlled_stop_joints",
    "controlled_stop_twist",
    "joint_targets",
    "limit_base_twist",
    "limit_joint_velocities",
    "require_stable",
]
