"""The compiled kernels' on-disk cache: compile them before the first cycle, and once after install.

Every kernel is ``numba.njit(cache=True)``: compiled on its first call and kept in numba's cache
(the ``__pycache__`` next to the module; keyed by the source file, the Python and numba versions
and the CPU). Loading the cache takes under a second; compiling it, in a fresh install, took 85 s
for the defaults' controller on the 2-core development VM (``gather_rows`` of the safety filter
alone about 19 s). A node that compiled inside its first cycle would miss it by that much, and one
that compiled before connecting would keep its users waiting, so:

- :func:`warm_up` steps a throwaway controller before a node answers its first cycle (both ROS
  nodes call it; afterwards the kernels are in memory);
- :func:`compile_kernels` (``loadshare compile-kernels``, which ``scripts/setup.sh`` runs) fills the
  cache for the controller in both configurations and for the simulator, so the first launch after
  install loads instead of compiling.
"""

from __future__ import annotations

import time

from loadshare.controller import Controller
from loadshare.params import ControllerParams


def warm_up(params: ControllerParams, cycles: int = 5) -> None:
    """Compile (or load) the controller's kernels before a node answers its first cycle.

    Steps a throwaway controller on a synthetic scene (a box ahead of the robot, the payload at
    rest). The node's own controller is not touched.
    """
    from loadshare.synthetic import Box2D, SyntheticBench

    controller = Controller(params)
    try:
        bench = SyntheticBench(
            model=controller.robot_model,
            boxes=[Box2D((1.3, 0.5), (0.356, 0.356))],
            payload=params.wrench,
        )
        bench.q_arm = controller.robot_model.nominal_arm_configuration()
        for _ in range(cycles):
            cmd = controller.step(bench.inputs(), params.dt_s)
            bench.apply(cmd.twist_base, cmd.joint_velocities_radps, params.dt_s)
    finally:
        controller.close()


def compile_kernels() -> dict[str, float]:
    """Fill the kernels' cache: the defaults' controller (the node's path), then half a second of
    the ``corner`` scenario simulated with the defaults and as its file is written (the thesis'
    controller: its obstacle model, the safety layer off), which adds the simulator's kernels.

    Returns:
        the wall time of each part [s] (``controller_defaults_s``, ``simulated_defaults_s``,
        ``simulated_thesis_s``) and their sum ``total_s``: tens of seconds when it compiled, about
        one second when the cache was already full.
    """
    import dataclasses

    from loadshare.sim.runner import measure_realtime_factor
    from loadshare.sim.scenario import load_scenario

    thesis_file = load_scenario("corner")
    parts = {
        "controller_defaults_s": lambda: warm_up(ControllerParams()),
        "simulated_defaults_s": lambda: measure_realtime_factor(
            dataclasses.replace(thesis_file, controller_overrides={}), duration_s=0.5
        ),
        "simulated_thesis_s": lambda: measure_realtime_factor(thesis_file, duration_s=0.5),
    }
    out: dict[str, float] = {}
    for name, run in parts.items():
        t0 = time.perf_counter()
        run()
        out[name] = time.perf_counter() - t0
    out["total_s"] = sum(out.values())
    return out
