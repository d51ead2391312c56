"""Where a control step's time goes: inside compiled code (numba kernels, daqp) or in Python around it.

Usage::

    PYTHONPATH=src .venv/bin/python scripts/compiled_share.py [--steps 1200]

Runs the scene of ``loadshare bench --only control_step`` (the same steps without a new scan, the
scan kept fresh off the clock) for the defaults (field model, safety layer on, variable admittance)
and for the thesis chain (thesis model, layer off). Every numba dispatcher bound at module level in
``loadshare`` and daqp's ``solve`` are wrapped with a timer that runs only inside the timed steps.
Prints per chain the median step, the time per step inside compiled code and the kernels by share.
The wrapper adds about 0.3 µs per call to both figures. A measuring aid for issue 16, not a
benchmark: ``loadshare bench`` has the figures of record.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import pkgutil
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.core.registry import CPUDispatcher

import loadshare
from loadshare.bench import _bench_scene
from loadshare.params import ControllerParams, ObstacleParams, SafetyParams

_SKIP = ("loadshare.ros", "loadshare.ros2", "loadshare.cli", "loadshare.report", "loadshare.campaign")


def _instrument(timed: dict[str, bool], seconds: dict[str, float], calls: collections.Counter[str]
                ) -> None:
    def wrap(fn: Callable[..., Any], label: str) -> Callable[..., Any]:
        def timed_call(*args: Any, **kwargs: Any) -> Any:
            if not timed["on"]:
                return fn(*args, **kwargs)
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            seconds[label] += time.perf_counter() - t0
            calls[label] += 1
            return out
        return timed_call

    wrapped: dict[int, Callable[..., Any]] = {}
    for info in pkgutil.walk_packages(loadshare.__path__, "loadshare."):
        if info.name.startswith(_SKIP):
            continue
        module = importlib.import_module(info.name)
        for name, obj in list(vars(module).items()):
            if isinstance(obj, CPUDispatcher):
                wrapped.setdefault(id(obj), wrap(obj, getattr(obj, "__name__", name)))
                setattr(module, name, wrapped[id(obj)])
    import loadshare.safety.qp as qp

    solve = qp.daqp.solve
    qp.daqp = type("_TimedDaqp", (), {"solve": staticmethod(wrap(solve, "daqp.solve"))})


def _run(params: ControllerParams, steps: int, timed: dict[str, bool]) -> list[float]:
    controller, bench = _bench_scene(params)
    controller.step(bench.inputs(with_scan=True), 0.01)
    t_scan = bench.t_s
    samples = []
    for k in range(steps + 300):
        inputs = bench.inputs(with_scan=False)
        timed["on"] = k >= 300  # warm-up first
        t0 = time.perf_counter()
        cmd = controller.step(inputs, 0.01)
        elapsed = time.perf_counter() - t0
        timed["on"] = False
        if k >= 300:
            samples.append(elapsed)
        bench.apply(cmd.twist_base, cmd.joint_velocities_radps, 0.01)
        if bench.t_s - t_scan > 0.1:
            controller.step(bench.inputs(with_scan=True), 0.0)
            t_scan = bench.t_s
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=1200, help="timed steps per chain")
    args = parser.parse_args()
    timed = {"on": False}
    seconds: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter[str] = collections.Counter()
    _instrument(timed, seconds, calls)
    chains = {
        "defaults": ControllerParams(),
        "thesis chain": ControllerParams(
            obstacle=ObstacleParams(model="thesis"), safety=SafetyParams(enabled=False)
        ),
    }
    for name, params in chains.items():
        seconds.clear()
        calls.clear()
        samples = _run(params, args.steps, timed)
        n = len(samples)
        inside = sum(seconds.values()) / n * 1e6
        print(f"{name}: step median {np.median(samples) * 1e6:.0f} µs, mean "
              f"{np.mean(samples) * 1e6:.0f} µs; inside compiled code {inside:.0f} µs per step "
              f"({sum(calls.values()) / n:.1f} calls), the rest in Python")
        for label, s in sorted(seconds.items(), key=lambda kv: -kv[1]):
            print(f"    {label:28s} {s / n * 1e6:6.1f} µs  {calls[label] / n:.2f} per step")


if __name__ == "__main__":
    main()
