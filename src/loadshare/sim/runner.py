"""Run a scenario: the simulator and the controller in a loop, with a recording and metrics.

:func:`run_scenario` steps ``Controller.step`` at its rate (``params.rate_hz``; the control period
must be an integer multiple of the scenario's physics step) against the :class:`Simulator`. Before
t = 0 the robot stands still for a moment with the human holding their share of the board; the F/T
sensor is tared with the mean reading of the last 0.5 s of it (the partner holding still, nobody
pushing).

The recording and its keys are described in :mod:`loadshare.sim.recording`. With the rear LIDAR on
(``sensors: {rear_lidar: true}``) the recording also has ``rear_scan_t_s`` (S,), ``rear_scan_ranges_m``
(S, B) float32 and ``rear_scan_pose_odom`` (S, 3), like the front scan's keys (empty without
``record_scans``), and the metadata a ``rear_scan`` entry; without it neither exists.
"""

from __future__ import annotations

import gc
import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from loadshare.arrays import FloatArray
from loadshare.controller import Controller
from loadshare.io_types import ControllerCommands, ControllerInputs
from loadshare.params import ControllerParams, require_choice, to_dict, write_text_atomic
from loadshare.sim.human import ForceProfileSpec
from loadshare.sim.metrics import compute_metrics
from loadshare.sim.model import check_control_period
from loadshare.sim.recording import (
    NON_DETERMINISTIC_KEYS,
    RECORDING_FILE,
    Recorder,
    Recording,
)
from loadshare.sim.scenario import Scenario, load_scenario
from loadshare.sim.simulator import ARM_COMMANDS, Simulator
from loadshare.sim.world import Region

ProgressCallback = Callable[[float, float], None]
METRICS_FILE = "metrics.json"
__all__ = [
    "METRICS_FILE",
    "NON_DETERMINISTIC_KEYS",
    "RECORDING_FILE",
    "Recording",
    "Result",
    "measure_realtime_factor",
    "run_scenario",
]


@dataclass
class Result:
    """The outcome of one run.

    Attributes:
        scenario: the scenario run.
        params: the controller parameters used (scenario overrides applied).
        seed: the noise seed.
        metrics: docs/spec.md §9 metrics (see :mod:`loadshare.sim.metrics`).
        recording: every signal at the control rate.
        interrupted: True when the run stopped early (exception or Ctrl-C).
        timings: wall time [s] of the loop (``total``) spent in ``controller``, ``simulator`` (of
            which ``lidar``); ``setup`` is building the model and settling, before the loop.
    """

    scenario: Scenario
    params: ControllerParams
    seed: int
    metrics: dict[str, Any]
    recording: Recording
    interrupted: bool = False
    timings: dict[str, float] = field(default_factory=dict)

    def save(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``recording.npz`` and ``metrics.json`` into ``out_dir`` (each atomically)."""
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        rec = self.recording.save(d / RECORDING_FILE)
        met = d / METRICS_FILE
        write_text_atomic(met, json.dumps(self.metrics, indent=2, allow_nan=False) + "\n")
        return {"recording": rec, "metrics": met}


class _GraspState:
    """The grasp and board-end state the recording keeps, read straight from the MuJoCo data."""

    def __init__(self, sim: Simulator) -> None:
        s = sim.sim
        self._model, self._data = sim.model, sim.data
        self._base_qpos, self._base_dof = s.base_qpos, s.base_dof
        self._i_grasp, self._i_end = int(s.body["grasp"]), int(s.body["board_end"])
        self._vel6 = np.zeros(6)  # MuJoCo's (angular, linear) object velocity

    def _velocity_odom(self, body_id: int) -> list[float]:
        """(vx, vy, vz, ωx, ωy, ωz) of a body's origin in ``odom`` axes."""
        mujoco.mj_objectVelocity(
            self._model, self._data, mujoco.mjtObj.mjOBJ_BODY, body_id, self._vel6, 0
        )
        wx, wy, wz, vx, vy, vz = self._vel6.tolist()
        return [vx, vy, vz, wx, wy, wz]

    def twists(self) -> tuple[list[float], list[float], FloatArray, FloatArray, list[float]]:
        """Grasp twists (absolute, relative to the base; base axes), grasp position, board_end
        position and velocity (odom) — in plain floats: this runs every control step."""
        d = self._data
        bx, by, yaw = d.qpos[self._base_qpos].tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        vbx, vby, wz = d.qvel[self._base_dof].tolist()
        p_grasp = d.xpos[self._i_grasp].copy()
        vx, vy, vz, ax, ay, az = self._velocity_odom(self._i_grasp)
        gx, gy, _ = p_grasp.tolist()
        rx, ry = gx - bx, gy - by
        # relative velocity: v_grasp − v_base − ω × r, with ω = (0, 0, wz), r = p_grasp − p_base
        # (z = 0)
        ux, uy, uz = vx - vbx + wz * ry, vy - vby - wz * rx, vz
        tw_abs = [c * vx + s * vy, -s * vx + c * vy, vz, c * ax + s * ay, -s * ax + c * ay, az]
        tw_rel = [c * ux + s * uy, -s * ux + c * uy, uz, c * ax + s * ay, -s * ax + c * ay, az - wz]
        p_end = d.xpos[self._i_end].copy()
        v_end = self._velocity_odom(self._i_end)[:3]
        return tw_abs, tw_rel, p_grasp, p_end, v_end


# The per-step rows of the recording, in the order the loop fills them (see ``run_scenario``).
_ROW_KEYS = (
    "t_s",
    "base_pose_odom",
    "base_twist_base",
    "base_twist_cmd",
    "joint_positions_rad",
    "joint_velocities_radps",
    "joint_targets_rad",
    "joint_velocity_cmd_radps",
    "grasp_position_odom",
    "grasp_twist_base",
    "grasp_twist_rel_base",
    "board_end_position_odom",
    "board_end_velocity_odom",
    "wrench_ft",
    "wrench_ext",
    "wrench_obs",
    "twist_base_virtual",
    "twist_base_virtual_held",
    "twist_ee_virtual",
    "x_error",
    "safety_scale",
    "damping_base",
    "tank_energy_j",
    "human_force_odom",
    "human_total_force_odom",
    "human_torque_odom",
    "human_hand_position_odom",
    "human_body_position_odom",
    "human_intent_speed_mps",
    "clearance_base_m",
    "clearance_board_m",
    "clearance_m",
    "control_step_us",
)


def _laser_pose_base(sim: Simulator, body_id: int) -> list[float]:
    """(x, y, yaw) of a laser body in ``base_link`` [m, m, rad], from the current state."""
    d, i_base = sim.data, sim.sim.body["base_link"]
    R_odom_base = d.xmat[i_base].reshape(3, 3)
    R_base_laser = R_odom_base.T @ d.xmat[body_id].reshape(3, 3)
    p = R_odom_base.T @ (d.xpos[body_id] - d.xpos[i_base])
    return [float(p[0]), float(p[1]), math.atan2(R_base_laser[1, 0], R_base_laser[0, 0])]


def _rear_scan_arrays(
    stamps_s: list[float], ranges_m: list[NDArray[np.float32]], poses: list[FloatArray], beams: int
) -> dict[str, NDArray[Any]]:
    """The recorded rear scans, stacked like the front ones (``rear_scan_*`` keys)."""
    return {
        "rear_scan_t_s": np.array(stamps_s),
        "rear_scan_ranges_m": (
            np.array(ranges_m, dtype=np.float32)
            if ranges_m
            else np.zeros((0, beams), dtype=np.float32)
        ),
        "rear_scan_pose_odom": np.array(poses).reshape(-1, 3),
    }


def _meta(sc: Scenario, params: ControllerParams, seed: int, sim: Simulator) -> dict[str, Any]:
    sp = sc.sensors
    laser_base = _laser_pose_base(sim, sim.sim.body["laser"])  # fixed on the chassis

    def region(r: Region | None) -> dict[str, list[float]] | None:
        return None if r is None else {"x_m": list(r.x_m), "y_m": list(r.y_m)}

    human: dict[str, Any] = {"model": sc.human.model, "weight_share": sc.human.weight_share}
    if isinstance(sc.human, ForceProfileSpec):
        human["frame"] = sc.human.frame
    else:
        human["waypoints_m"] = [list(p) for p in sc.human.waypoints_m]
    return {
        "scenario": sc.name,
        "description": sc.description,
        "source": sc.source,
        "seed": seed,
        "duration_s": sc.duration_s,
        "physics_dt_s": sc.physics_dt_s,
        "control_dt_s": params.dt_s,
        "controller": params.obstacle.model,
        "params": to_dict(params),
        "obstacles": [
            {
                "name": o.name,
                "shape": o.shape,
                "center_m": list(o.center_m),
                "yaw_rad": o.yaw_rad,
                "half_extents_m": list(o.half_extents_m),
                "velocity_mps": list(o.velocity_mps),
            }
            for o in sc.obstacles
        ],
        "success_region": region(sc.success_region),
        "passage_region": region(sc.passage_region),
        "human": human,
        "footprint_m": [list(p) for p in params.costmap.footprint_m],
        "scan": {
            "angle_min_rad": sp.scan_angle_min_rad,
            "angle_increment_rad": sp.scan_angle_increment_rad,
            "range_min_m": sp.scan_range_min_m,
            "range_max_m": sp.scan_range_max_m,
            "beams": sp.scan_beams,
            "laser_xy_base_m": laser_base[:2],
        },
        "start_pose_odom": list(sc.start_pose_odom),
    }


def _without_negative_zero(value: Any) -> Any:
    # -0.0 (a sum of nothing times a negative factor, say) reads as a sign where there is none.
    if isinstance(value, float):
        return value + 0.0  # -0.0 + 0.0 == +0.0; every other float is unchanged
    if isinstance(value, dict):
        return {k: _without_negative_zero(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_without_negative_zero(v) for v in value]
    return value


def run_scenario(
    scenario: Scenario | str | os.PathLike[str],
    controller_params: ControllerParams | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    *,
    out_dir: str | os.PathLike[str] | None = None,
    record_scans: bool = True,
    arm_command: str = "velocity",
    metrics_extra: Mapping[str, Any] | None = None,
    on_step: Callable[[ControllerInputs, ControllerCommands], None] | None = None,
) -> Result:
    """Simulate one scenario with the controller in the loop.

    Args:
        scenario: a :class:`Scenario`, a built-in name or a path to a scenario file.
        controller_params: parameters (thesis defaults when None); the scenario's ``controller``
            overrides are applied on top.
        seed: seed of the sensor noise (the run is deterministic for a fixed seed).
        progress: called as ``progress(t_s, duration_s)`` about every 0.5 s of simulated time.
        out_dir: when given, the result is saved there, also when the run is interrupted
            (then the exception is re-raised after saving what was recorded).
        record_scans: keep every LaserScan in the recording (the rear LIDAR's too, when on).
        arm_command: how the simulated UR10 follows the commands: ``velocity`` (the streamed joint
            velocities, as the ROS node sends them by default) or ``position`` (the streamed joint
            targets); see :mod:`loadshare.sim.simulator`.
        metrics_extra: further keys for the metrics (the command line's ``controller_source``).
        on_step: called with each control cycle's inputs and commands, after the cycle is
            recorded and before the physics steps (the live view, :mod:`loadshare.report.live`).

    Raises:
        ParameterError: bad scenario or parameters (nothing is written then), including a control
            period that is not an integer multiple of the physics step.
    """
    sc = load_scenario(scenario)
    params = sc.controller_params(controller_params)
    dt = params.dt_s
    check_control_period(dt, sc.physics_dt_s)
    require_choice("arm_command", arm_command, ARM_COMMANDS)
    setup0 = time.perf_counter()
    # nothing reads the controller's costmap here (the report replays one from the scans), so the
    # field model need not keep its display map: the same commands (Controller's docstring)
    controller = Controller(params, display_costmap=False)
    rm = controller.robot_model
    q0 = (
        np.asarray(sc.arm_configuration_rad)
        if sc.arm_configuration_rad is not None
        else rm.nominal_arm_configuration(rm.equilibrium_grasp_pose_base(params.admittance))
    )
    rng = np.random.default_rng(seed)
    sim = Simulator(
        sc,
        params.robot,
        params.limits,
        arm_configuration_rad=q0,
        control_dt_s=dt,
        rng=rng,
        arm_command=arm_command,
    )
    # Tare with the mean reading of the settling phase: a single sample would keep its noise
    # (one σ) as a bias, which a pull then turns into a steady sideways drift.
    controller.tare(sim.tare_wrench_ft, sim.tare_arm_positions_rad)
    n_ticks = max(1, round(sc.duration_s / dt))
    rec = Recorder(n_ticks, len(sc.obstacles))
    rear_t: list[float] = []
    rear_ranges: list[NDArray[np.float32]] = []
    rear_pose: list[FloatArray] = []
    a = rec.a
    rows = tuple(a[key] for key in _ROW_KEYS)
    twists_limited, contact_count, contact_onsets = (
        a["base_twist_limited"],
        a["contact_count"],
        a["contact_onsets"],
    )
    obstacles = sim.obstacles
    obstacle_positions = a["obstacle_positions_odom"]
    if not obstacles.any_moving:  # the same centres in every row
        obstacle_positions[:] = obstacles.positions_m(0.0)
    grasp = _GraspState(sim)
    t_controller = 0.0
    t_sim = 0.0
    last_t: float | None = None
    every = max(1, round(0.5 / dt))
    interrupted = True
    wall0 = time.perf_counter()
    wall_start_unix_s = time.time()  # the epoch stamp of t = 0 in exports
    setup_s = wall0 - setup0
    # The loop makes almost no reference cycles (93 objects in the 55 s of `corner`): refcounting
    # frees its garbage, and the cyclic collector's passes over the young objects would only cost
    # time (≈ 5 % of the run). Paused for the loop, re-enabled after.
    gc_enabled = gc.isenabled()
    gc.disable()
    try:
        for k in range(n_ticks):
            inputs = sim.inputs()
            step_dt = dt if last_t is None else inputs.t_s - last_t
            last_t = inputs.t_s
            t0 = time.perf_counter_ns()
            cmd = controller.step(inputs, step_dt)
            t1 = time.perf_counter_ns()
            sim.set_commands(
                cmd.twist_base, cmd.joint_positions_target_rad, cmd.joint_velocities_radps
            )
            # obstacle.scan_ingest = after_commands: the cycle's scans go in now, after its
            # commands, as a ROS node does; worker: handed to its thread, beside the physics. Its
            # time is the controller's (with the worker, only the hand-over; the wait for it is in
            # the next step).
            t2 = time.perf_counter_ns()
            controller.ingest_pending()
            t1 += time.perf_counter_ns() - t2
            t_controller += (t1 - t0) * 1e-9
            q, qd = sim.arm_state()
            tw_abs, tw_rel, p_grasp, p_end, v_end = grasp.twists()
            cb, cbo = sim.clearances_m()
            hand = sim.hand
            sig = cmd.signals
            row = (  # in _ROW_KEYS order
                inputs.t_s,
                sim.base_pose_odom(),
                sim.base_twist_base(),
                cmd.twist_base,
                q,
                qd,
                cmd.joint_positions_target_rad,
                cmd.joint_velocities_radps,
                p_grasp,
                tw_abs,
                tw_rel,
                p_end,
                v_end,
                inputs.wrench.wrench_ft,
                sig.wrench_ext,
                sig.wrench_obs,
                sig.twist_base_virtual,
                sig.twist_base_virtual_held,
                sig.twist_ee_virtual,
                sig.x_error,
                sig.safety_scale,
                sig.damping_base,
                sig.tank_energy_j,
                hand.effort_force_odom,
                hand.force_odom,
                hand.torque_odom,
                hand.hand_position_odom,
                hand.body_position_odom,
                hand.intent_speed_mps,
                cb,
                cbo,
                min(cb, cbo),
                (t1 - t0) * 1e-3,
            )
            for array, value in zip(rows, row, strict=True):
                array[k] = value
            if obstacles.any_moving:
                obstacle_positions[k] = obstacles.positions_m(inputs.t_s)
            rec.status.append(cmd.status.code.value)
            rec.status_detail.append(str(cmd.status))
            if record_scans and inputs.scan is not None:
                rec.scan_t.append(inputs.scan.stamp_s)
                rec.scan_ranges.append(np.asarray(inputs.scan.ranges_m, dtype=np.float32))
                rec.scan_pose.append(np.asarray(inputs.odometry.pose_odom, dtype=float))
            if record_scans and inputs.rear_scan is not None:
                rear_t.append(inputs.rear_scan.stamp_s)
                rear_ranges.append(np.asarray(inputs.rear_scan.ranges_m, dtype=np.float32))
                rear_pose.append(np.asarray(inputs.odometry.pose_odom, dtype=float))
            if on_step is not None:
                on_step(inputs, cmd)
            t2 = time.perf_counter_ns()
            report = sim.step()
            t_sim += (time.perf_counter_ns() - t2) * 1e-9
            twists_limited[k] = sim.limited_base_command
            contact_count[k] = report.max_count
            contact_onsets[k] = report.onsets
            rec.contact_pairs.append(";".join(sorted(report.pairs)) if report.pairs else "")
            rec.n = k + 1
            if progress is not None and (k + 1) % every == 0:
                progress(float((k + 1) * dt), float(n_ticks * dt))
        interrupted = False
    finally:
        wall = time.perf_counter() - wall0
        if gc_enabled:
            gc.enable()
        controller.close()  # the costmap's update thread
        arrays = rec.finish(sc.sensors.scan_beams)
        meta = _meta(sc, params, seed, sim)
        meta["wall_start_unix_s"] = wall_start_unix_s
        if sim.rear_lidar is not None:
            arrays.update(_rear_scan_arrays(rear_t, rear_ranges, rear_pose, sc.sensors.scan_beams))
            meta["rear_scan"] = {
                **{k: v for k, v in meta["scan"].items() if k != "laser_xy_base_m"},
                "laser_pose_base": _laser_pose_base(sim, sim.rear_lidar.body_id),
            }
        meta["interrupted"] = interrupted
        extra: dict[str, Any] = {
            "seed": seed,
            "obstacle_enabled": params.obstacle.enabled,
            "interrupted": interrupted,
            "variable_admittance": controller.variable is not None,
            **(metrics_extra or {}),
        }
        if controller.variable is None:
            extra["tank_min_j"] = None  # no tank (the recorded level is 0)
        metrics = _without_negative_zero(compute_metrics(
            arrays, sc, controller=params.obstacle.model, wall_time_s=wall, extra=extra
        ))
        result = Result(
            scenario=sc,
            params=params,
            seed=seed,
            metrics=metrics,
            recording=Recording(arrays, meta),
            interrupted=interrupted,
            timings={
                "controller": t_controller,
                "simulator": t_sim,
                "lidar": sim.lidar_time_s,
                "total": wall,
                "setup": setup_s,
            },
        )
        if out_dir is not None:
            result.save(out_dir)
    return result


def measure_realtime_factor(
    scenario: Scenario | str = "corner",
    *,
    duration_s: float | None = None,
    seed: int = 0,
    controller_params: ControllerParams | None = None,
) -> dict[str, float]:
    """Run a scenario and report its real-time factor and where the wall time went.

    Args:
        scenario: a :class:`Scenario` or a built-in name.
        duration_s: a shorter (or longer) run than the scenario's.
        seed: the sensor noise seed.
        controller_params: as for :func:`run_scenario` (thesis defaults when None).

    Returns:
        ``sim_realtime_factor`` (simulated / wall time), and the wall-time shares ``controller_s``,
        ``simulator_s`` (physics, sensors, human), ``lidar_s`` (part of the simulator's),
        ``recording_s`` (the rest: bookkeeping, clearance, recording), ``total_s``, ``sim_time_s``.
    """
    sc = load_scenario(scenario)
    if duration_s is not None:
        sc = sc.with_duration(duration_s)
    r = run_scenario(sc, controller_params, seed=seed, record_scans=False)
    t = r.timings
    sim_time = float(r.metrics["duration_s"])
    return {
        "sim_realtime_factor": sim_time / t["total"] if t["total"] > 0 else math.inf,
        "controller_s": t["controller"],
        "simulator_s": t["simulator"],
        "lidar_s": t["lidar"],
        "recording_s": t["total"] - t["controller"] - t["simulator"],
        "total_s": t["total"],
        "sim_time_s": sim_time,
    }
