"""Benchmarks behind ``loadshare bench``: they print figures and never fail on timing.

Each benchmark returns a dict of figures; medians and p99 are over repeated calls in one run, on
whatever else the (shared) machine is doing, so compare ratios measured in the same run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from loadshare.controller import Controller
from loadshare.costmap import Costmap
from loadshare.params import ControllerParams, ObstacleParams, SafetyParams
from loadshare.synthetic import Box2D, SyntheticBench

SPEC_KEYS = (
    "control_step_us_p50",
    "control_step_us_p99",
    "costmap_update_ms_p50",
    "costmap_update_ms_p99",
    "field_update_ms_p50",
    "safety_filter_us_p50",
    "sim_realtime_factor",
    "ros_latency_ms_p50",
    "ros_latency_ms_p99",
    "ros2_latency_ms_p50",
    "ros2_latency_ms_p99",
)


def _percentiles_us(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s) * 1e6
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def _bench_scene(params: ControllerParams | None = None) -> tuple[Controller, SyntheticBench]:
    controller = Controller(params or ControllerParams())
    bench = SyntheticBench(
        model=controller.robot_model,
        boxes=[
            Box2D((1.3, 0.5), (0.356, 0.356)),
            Box2D((1.0, -0.9), (0.356, 0.356)),
            Box2D((0.0, 1.5), (4.0, 0.1)),
            Box2D((0.0, -1.5), (4.0, 0.1)),
        ],
        payload=controller.params.wrench,
    )
    bench.q_arm = controller.robot_model.nominal_arm_configuration()
    bench.wrench_human_grasp = np.array([5.0, 1.0, 0.0, 0.0, 0.0, 0.2])
    return controller, bench


def bench_control_step(n: int = 2000, n_paced: int = 200) -> dict[str, float]:
    """Median/p99 of one ``Controller.step`` without a costmap update (no new scan) [µs].

    With the default parameters (field model, safety filter on), and the thesis' chain alone
    (thesis obstacle model, filter off: ``control_step_no_safety_us_*``, issue 2's figure). The
    steps run back to back, the two controllers in turn, 20 steps each
    (:func:`_interleaved_step_samples`), so that their ratio ``control_step_over_thesis_*`` is
    measured over the same seconds. Three more figures of the defaults say what a real loop pays:

    - ``*_paced_*``: a 9 ms sleep before each step, as a 100 Hz loop idles between its cycles
      (the figure that predicts a 100 Hz node's cycle);
    - ``*_spin_paced_*``: a 9 ms busy wait instead (the core never idles);
    - ``*_cold_*``: the caches evicted before each step (a 64 MB array read), so the step runs
      from memory: the cost of its footprint, code and data, whatever the machine's idle does.

    ``reference_loop_*``: a fixed loop of plain float arithmetic (no numpy, no allocation, a
    working set of a few cache lines) after the same sleep and busy wait, in the same run: how
    much the machine itself slows any code after an idle period.
    """
    default = ControllerParams()
    thesis = ControllerParams(
        obstacle=ObstacleParams(model="thesis"), safety=SafetyParams(enabled=False)
    )
    full, bare = _interleaved_step_samples(n, (default, thesis))
    full_paced = _control_step_samples(n_paced, default, pause_s=0.009)
    bare_paced = _control_step_samples(n_paced, thesis, pause_s=0.009)
    full_spin = _control_step_samples(n_paced, default, pause_s=0.009, spin=True)
    full_cold = _control_step_samples(n_paced, default, evict=True)
    bare_cold = _control_step_samples(n_paced, thesis, evict=True)
    reference = _reference_loop_p50_us(n_paced)
    return {"control_step_us_p50": full[0], "control_step_us_p99": full[1],
            "control_step_no_safety_us_p50": bare[0], "control_step_no_safety_us_p99": bare[1],
            # issue 16: the defaults against the thesis chain, measured in this run
            "control_step_over_thesis_p50": full[0] / bare[0],
            "control_step_over_thesis_p99": full[1] / bare[1],
            "control_step_paced_us_p50": full_paced[0], "control_step_paced_us_p99": full_paced[1],
            "control_step_no_safety_paced_us_p50": bare_paced[0],
            "control_step_paced_over_back_to_back_p50": full_paced[0] / full[0],
            "control_step_spin_paced_us_p50": full_spin[0],
            "control_step_spin_paced_over_back_to_back_p50": full_spin[0] / full[0],
            "control_step_cold_us_p50": full_cold[0], "control_step_cold_us_p99": full_cold[1],
            "control_step_no_safety_cold_us_p50": bare_cold[0],
            "control_step_cold_over_back_to_back_p50": full_cold[0] / full[0],
            "control_step_cold_over_thesis_p50": full_cold[0] / bare_cold[0],
            # the machine: the same pauses before a loop of plain float arithmetic
            "reference_loop_us_p50": reference["none"],
            "reference_loop_paced_us_p50": reference["sleep"],
            "reference_loop_spin_paced_us_p50": reference["spin"],
            "reference_loop_paced_over_back_to_back_p50": reference["sleep"] / reference["none"],
            "reference_loop_spin_paced_over_back_to_back_p50": reference["spin"] / reference["none"]}


def _pause(pause_s: float, spin: bool) -> None:
    """Sleep ``pause_s``, or (``spin``) busy-wait it on the clock."""
    if not spin:
        time.sleep(pause_s)
        return
    t_end = time.perf_counter() + pause_s
    while time.perf_counter() < t_end:
        pass


_EVICT_BYTES = 64 * 1024 * 1024  # more than any last-level cache this code runs on


def _evict_caches(buffer: np.ndarray) -> None:
    """Read ``buffer`` through (the caches then hold it instead of what ran before)."""
    float(buffer.sum())


def _reference_work() -> float:
    """About 400 µs of plain float arithmetic in the interpreter, as long as a step of the
    defaults (the bench's yardstick of the machine)."""
    total = 0.0
    for i in range(8000):
        total += i * 0.5
    return total


def _reference_loop_p50_us(n: int) -> dict[str, float]:
    """Medians of :func:`_reference_work` [µs]: back to back (``none``), after a 9 ms sleep
    (``sleep``) and after a 9 ms busy wait (``spin``), ``n`` each. The three run in rounds of 20
    (sleep, spin, then back to back: the busy wait keeps the core awake) so that the machine's
    swings of speed over seconds fall on all three alike."""
    samples: dict[str, list[float]] = {"sleep": [], "spin": [], "none": []}
    for _ in range(max(1, n // 20)):
        for mode, values in samples.items():
            for _ in range(20):
                if mode != "none":
                    _pause(0.009, spin=mode == "spin")
                t0 = time.perf_counter()
                _reference_work()
                values.append(time.perf_counter() - t0)
    return {mode: _percentiles_us(values)[0] for mode, values in samples.items()}


class _StepLoop:
    """One controller stepped on the bench scene, its step times collected (no scan in a timed step;
    a fresh scan every 0.1 s, off the clock)."""

    def __init__(self, params: ControllerParams) -> None:
        self.controller, self.bench = _bench_scene(params)
        self.controller.step(self.bench.inputs(with_scan=True), 0.01)
        self._t_scan_s = self.bench.t_s
        self.samples: list[float] = []

    def run(self, n: int, pause_s: float = 0.0, spin: bool = False,
            buffer: np.ndarray | None = None) -> None:
        """``n`` timed steps, each after a pause of ``pause_s`` (a sleep, or a busy wait with
        ``spin``) or with the caches evicted first (``buffer``)."""
        controller, bench = self.controller, self.bench
        for _ in range(n):
            inputs = bench.inputs(with_scan=False)
            if pause_s > 0.0:
                _pause(pause_s, spin)
            if buffer is not None:
                _evict_caches(buffer)
            t0 = time.perf_counter()
            cmd = controller.step(inputs, 0.01)
            self.samples.append(time.perf_counter() - t0)
            bench.apply(cmd.twist_base, cmd.joint_velocities_radps, 0.01)
            if bench.t_s - self._t_scan_s > 0.1:  # keep the scan fresh, off the clock
                controller.step(bench.inputs(with_scan=True), 0.0)
                self._t_scan_s = bench.t_s


def _control_step_samples(
    n: int, params: ControllerParams, pause_s: float = 0.0, spin: bool = False,
    evict: bool = False,
) -> tuple[float, float]:
    """Median and p99 [µs] of ``n`` steps: back to back, after a pause of ``pause_s`` (a sleep,
    or a busy wait with ``spin``), or after the caches were evicted (``evict``)."""
    loop = _StepLoop(params)
    try:
        loop.run(n, pause_s, spin, np.ones(_EVICT_BYTES // 8) if evict else None)
    finally:
        loop.controller.close()
    return _percentiles_us(loop.samples)


def _interleaved_step_samples(n: int, params: Sequence[ControllerParams],
                              block: int = 20) -> list[tuple[float, float]]:
    """Median and p99 [µs] of ``n`` back-to-back steps of each parameter set, the controllers
    stepped in turn, ``block`` steps each: a shared VM whose speed drifts over seconds (this one
    swings by 2× within minutes) slows them alike, so the ratio of their figures holds. (Run one
    after the other, the same code gave ratios from 1.2 to 3.0 on one afternoon.)"""
    loops = [_StepLoop(p) for p in params]
    try:
        for _ in range(max(1, n // block)):
            for loop in loops:
                loop.run(block)
    finally:
        for loop in loops:
            loop.controller.close()
    return [_percentiles_us(loop.samples) for loop in loops]


def bench_costmap_update(n: int = 500) -> dict[str, float]:
    """Median/p99 of one costmap update from a 1081-beam scan [ms]."""
    controller, bench = _bench_scene()
    costmap = Costmap(controller.params.costmap)
    scan = bench.scan()
    T = controller.robot_model.frame_pose_base(np.zeros(6), "laser")
    pose_laser = np.array([T[0, 3], T[1, 3], 0.0])
    pose_base = np.zeros(3)
    samples = []
    for k in range(n):
        pose_base[0] = pose_laser[0] - T[0, 3] + 0.001 * (k % 7)
        t0 = time.perf_counter()
        costmap.update_from_scan(scan, pose_laser, pose_base)
        samples.append(time.perf_counter() - t0)
    p50, p99 = _percentiles_us(samples)
    return {"costmap_update_ms_p50": p50 / 1e3, "costmap_update_ms_p99": p99 / 1e3}


def bench_safety() -> dict[str, Any]:
    """The safety filter's cost per control step with a full 1081-beam scan [µs]."""
    from loadshare.safety.benchmark import bench_safety_filter

    return bench_safety_filter()


def bench_field(n: int = 300) -> dict[str, float]:
    """Field model: update per scan with one and two 1081-beam LIDARs [ms], query per step [µs]."""
    from loadshare.footprint import footprint_half_extents
    from loadshare.obstacles.field_model import FieldObstacleModel, planar_pose_of

    controller, bench = _bench_scene()
    p = controller.params
    rm = controller.robot_model
    front = planar_pose_of(rm.frame_pose_base(np.zeros(6), "laser"))
    rear = planar_pose_of(rm.frame_pose_base(np.zeros(6), "rear_laser"))
    T_end = rm.frame_pose_base(bench.q_arm, "board_end")
    board = planar_pose_of(rm.frame_pose_base(bench.q_arm, "board"))
    scan = bench.scan()
    bench.pose_odom = np.array([0.0, 0.0, np.pi])  # the rear LIDAR's view: the same scene behind
    rear_scan = bench.scan()
    bench.pose_odom = np.zeros(3)
    out: dict[str, float] = {}
    half = footprint_half_extents(p.costmap.footprint_m)
    # "two": the controller's path, both scans of a cycle in one pass (ingest_scans); "two_per_scan":
    # one full update per scan (ingest_scan twice), the path before issue 16's one pass, same state.
    # The three are timed in turn within each cycle, so that a machine whose speed drifts (a shared
    # VM) slows them alike and their ratio holds.
    models = {label: FieldObstacleModel(p.field_model, half, p.robot.board_length_m)
              for label in ("one", "two", "two_per_scan")}
    both = [(scan, front), (rear_scan, rear)]
    samples: dict[str, list[float]] = {label: [] for label in models}
    for k in range(n):
        for sc, _ in both:
            sc.stamp_s = 0.025 * k
        for label, model in models.items():
            t0 = time.perf_counter()
            if label == "one":
                model.ingest_scans(both[:1], np.zeros(3), T_end, board)
            elif label == "two":
                model.ingest_scans(both, np.zeros(3), T_end, board)
            else:
                for sc, lp in both:
                    model.ingest_scan(sc, np.zeros(3), lp, T_end, board)
            samples[label].append(time.perf_counter() - t0)
    out["field_update_ms_p50"], p99 = (v / 1e3 for v in _percentiles_us(samples["one"]))
    out["field_update_ms_p99"] = p99
    out["field_update_two_lidars_ms_p50"] = _percentiles_us(samples["two"])[0] / 1e3
    out["field_update_two_lidars_per_scan_ms_p50"] = _percentiles_us(samples["two_per_scan"])[0] / 1e3
    out["field_update_two_lidars_one_pass_over_per_scan"] = float(
        np.median(np.asarray(samples["two"]) / np.asarray(samples["two_per_scan"])))
    q = []
    wrench = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(n):
        t0 = time.perf_counter()
        models["two"].step(np.zeros(3), wrench, 0.01, board)
        q.append(time.perf_counter() - t0)
    out["field_query_us_p50"] = _percentiles_us(q)[0]
    return out


def bench_simulator(repeats: int = 3) -> dict[str, Any]:
    """Real-time factor of ``corner`` (LIDAR 40 Hz, controller 100 Hz) and where the time goes.

    ``sim_realtime_factor`` is the median of ``repeats`` runs with **the defaults** (field model,
    safety layer on, variable admittance: the scenario file's thesis pins dropped), issue 16's figure.
    Alternating with them: the file as written (the thesis' controller: thesis model, layer off,
    ``sim_corner_thesis_realtime_factor``) and the same with the synchronous map
    (``costmap.map_latency_cycles = 0``: the update inside the control cycle, no overlap;
    ``sim_corner_synchronous_realtime_factor``). ``sim_corner_defaults_over_thesis`` is the ratio of
    the two medians. The time shares are those of the median default run.
    """
    import dataclasses

    from loadshare.sim.runner import measure_realtime_factor
    from loadshare.sim.scenario import load_scenario

    thesis_file = load_scenario("corner")
    defaults = dataclasses.replace(thesis_file, controller_overrides={})
    base = ControllerParams()
    synchronous = dataclasses.replace(
        base, costmap=dataclasses.replace(base.costmap, map_latency_cycles=0)
    )
    for warm_up in (defaults, thesis_file):  # compile (or load) the kernels off the clock
        measure_realtime_factor(warm_up, duration_s=0.5)
    runs, thesis_rtf, sync_rtf = [], [], []
    for _ in range(repeats):
        runs.append(measure_realtime_factor(defaults))
        thesis_rtf.append(measure_realtime_factor(thesis_file)["sim_realtime_factor"])
        sync_rtf.append(
            measure_realtime_factor(thesis_file, controller_params=synchronous)["sim_realtime_factor"]
        )
    runs.sort(key=lambda f: f["sim_realtime_factor"])
    figures = runs[len(runs) // 2]
    out: dict[str, Any] = {
        k if k == "sim_realtime_factor" else f"sim_corner_{k}": v for k, v in figures.items()
    }
    out["sim_corner_realtime_factor_runs"] = [round(f["sim_realtime_factor"], 2) for f in runs]
    out["sim_corner_thesis_realtime_factor"] = float(np.median(thesis_rtf))
    out["sim_corner_thesis_realtime_factor_runs"] = [round(r, 2) for r in thesis_rtf]
    out["sim_corner_synchronous_realtime_factor"] = float(np.median(sync_rtf))
    out["sim_corner_defaults_over_thesis"] = (
        out["sim_realtime_factor"] / out["sim_corner_thesis_realtime_factor"]
    )
    return out


def bench_report() -> dict[str, Any]:
    """Animation encode time per simulated second and HTML report generation time."""
    from loadshare.report.bench import report_benchmarks

    return report_benchmarks()


def bench_ros2() -> dict[str, Any]:
    """WrenchStamped → cmd_vel latency over ROS 2 (Fast DDS) on loopback, in ``.venv-ros2``."""
    from loadshare.ros2.bench import ros2_latency

    return ros2_latency()


def bench_ros() -> dict[str, Any]:
    """WrenchStamped → cmd_vel latency on loopback and the node's loop rate at 100 and 500 Hz."""
    from loadshare.ros.bench import ros_latency

    return ros_latency()


def bench_campaign() -> dict[str, Any]:
    """Campaign throughput: stress episodes per second with ``--jobs 1`` and ``--jobs 2``, and the ratio."""
    from loadshare.campaign.bench import bench_campaign as run

    return run()


def available_benchmarks() -> dict[str, Callable[[], dict[str, Any]]]:
    """Benchmarks by name, in the order they run."""
    benches: dict[str, Callable[[], dict[str, Any]]] = {
        "control_step": bench_control_step,
        "costmap_update": bench_costmap_update,
        "safety_filter": bench_safety,
        "field": bench_field,
        "simulator": bench_simulator,
        "report": bench_report,
        "ros2": bench_ros2,
        "ros": bench_ros,
        "campaign": bench_campaign,
    }
    return benches


def run_benchmarks(
    names: list[str] | None = None, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Run the named benchmarks (all when None); every SPEC key is present (None = not measured)."""
    benches = available_benchmarks()
    out: dict[str, Any] = dict.fromkeys(SPEC_KEYS)
    not_measured: list[str] = []
    for name, fn in benches.items():
        if names and name not in names:
            continue
        if progress:
            progress(name)
        out.update(fn())
    not_measured = [k for k in SPEC_KEYS if out[k] is None]
    out["not_measured"] = not_measured
    return out
