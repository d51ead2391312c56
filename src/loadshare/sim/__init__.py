"""MuJoCo simulator of the Thing, human partner models, scenarios, the runner and its metrics.

Public API::

    from loadshare.sim import load_scenario, list_scenarios, run_scenario, Result, Recording
    result = run_scenario("cluttered", seed=0)
    result.metrics["success"], result.recording["base_pose_odom"]

Importing this package does not import MuJoCo or the controller; the names load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Scenario": "loadshare.sim.scenario",
    "load_scenario": "loadshare.sim.scenario",
    "list_scenarios": "loadshare.sim.scenario",
    "parse_scenario": "loadshare.sim.scenario",
    "run_scenario": "loadshare.sim.runner",
    "measure_realtime_factor": "loadshare.sim.runner",
    "Result": "loadshare.sim.runner",
    "Recording": "loadshare.sim.runner",
    "Simulator": "loadshare.sim.simulator",
    "METRIC_KEYS": "loadshare.sim.metrics",
    "compute_metrics": "loadshare.sim.metrics",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'loadshare.sim' has no attribute {name!r}")
