"""One control cycle of loadshare: sensor inputs in, base and arm commands out (docs/spec.md §2).

Data flow of :meth:`Controller.step` (thesis Fig. 6.1)::

    inputs ─► checks (shape, finiteness, stamps) ─► FK of the measured arm
    wrench ─► tare / gravity / adjoint / deadband / low-pass ─► F_ext (grasp origin, base_link axes)
    scan   ─► obstacle model (obstacles/model.py, picked by obstacle.model) ─► F_obs, speed cap
           thesis: rolling-window costmap ─► F_obs = −k_obs ∇U                  (6.1)
           field (default): memory, human mask, footprint field with torque, direction
    F_ext, F_obs ─► two-mass admittance (ZOH)  ─► virtual base and EE twists    (6.3)–(6.5)
    virtual twists ─► task-priority IK ─► base twist and joint velocities         (6.21)
    ─► safety filter (footprint braking constraint) ─► limits (speed, acceleration, tool, joints)
    ─► cmd_vel (base_link), joint velocities and streamed joint targets

Any fault (stale or invalid input, FT saturation, disabled) brings the robot to a controlled stop
within the limits and holds it; the fault is named in the status. The module imports neither ROS nor
MuJoCo.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import weakref
from collections.abc import Callable

import numpy as np

from loadshare._blas_kernels import points_in_frame
from loadshare._controller_kernels import cover_board_and_arm, desired_pose_error
from loadshare.admittance import TwoMassAdmittance, equilibrium_pose_base, x_error_from_poses
from loadshare.costmap import Costmap
from loadshare.errors import InputError, ParameterError
from loadshare.footprint import footprint_half_extents
from loadshare.ik import TaskPriorityIK
from loadshare.ingest_worker import IngestWorker
from loadshare.input_check import InputFault, check_inputs, finite_float
from loadshare.io_types import (
    ControllerCommands,
    ControllerInputs,
    ControllerSignals,
    FloatArray,
    ScanInput,
    Status,
    StatusCode,
)
from loadshare.kinematics import RobotModel
from loadshare.obstacles.field_model import planar_pose_of
from loadshare.obstacles.model import ModelContext, ObstacleModel, ScanObservation, no_points
from loadshare.obstacles.registry import make_obstacle_model
from loadshare.params import ControllerParams
from loadshare.rotations import matrix_from_rotvec, rotvec_from_matrix
from loadshare.safety.filter import SafetyFilter
from loadshare.safety.limits import CommandLimiter, bound_ee_offset, joint_targets
from loadshare.safety.param_check import ParameterRamp, require_stable
from loadshare.safety.scan_points import ScanFusion, novel_scan_points
from loadshare.variable_admittance import VariableAdmittance, variable_enabled
from loadshare.wrench import WrenchPipeline

# the board is above what is inside its outline, the arm is not (SafetyFilter.set_extra_shapes)
_BOARD_AND_ARM_ABOVE_INSIDE = np.array([True, False])
# the cycle's statuses without a fault (Status is frozen: one instance each serves every cycle)
_OK = Status()
_BLOCKED = Status(code=StatusCode.BLOCKED, message="pulled into a dead end")
_FILTER_STATUS: dict[str, Status] = {}  # per safety-filter state, made on its first cycle
_MAX_TARGET_LEAD_RAD = (
    0.05  # [rad] how far a streamed joint target may run ahead of the measurement
)
_FAULT_ORDER = (
    StatusCode.INVALID_INPUT,
    StatusCode.STALE_INPUT,
    StatusCode.FT_SATURATED,
    StatusCode.DISABLED,
)


class Controller:
    """The loadshare controller: admittance + obstacle avoidance + whole-body IK.

    Args:
        params: every parameter (thesis defaults when omitted).
        robot_model: a prebuilt kinematic model (built from ``params.robot`` when omitted).
        display_costmap: keep :attr:`costmap` up to date for a ROS node to publish (the default).
            The ``field`` model does not read a costmap, so the simulator, which publishes
            nothing, builds the controller with False: the same commands, without the map's
            per-scan update (its :attr:`costmap` then stays empty). The ``thesis`` model reads its
            costmap and always keeps it.
    """

    def __init__(
        self, params: ControllerParams | None = None, robot_model: RobotModel | None = None,
        *, display_costmap: bool = True,
    ) -> None:
        self.params = params if params is not None else ControllerParams()
        require_stable(
            self.params
        )  # unstable admittance at this rate: ParameterError naming the field
        self.robot_model = robot_model if robot_model is not None else RobotModel(self.params.robot)
        self.wrench_pipeline = WrenchPipeline(self.params.wrench)
        self.admittance = TwoMassAdmittance(self.params.admittance)
        # issue 14: scheduled base damping with an energy tank (None: the thesis' constant gains)
        self.variable: VariableAdmittance | None = (
            VariableAdmittance(self.params.admittance) if variable_enabled(self.params) else None
        )
        self.ik = TaskPriorityIK(self.robot_model, self.params.ik, self.params.limits)
        # X_eq (6.6): position given in arm_base_link, orientation in base_link axes.
        self.p_eq_base, self.R_eq_base = equilibrium_pose_base(
            self.params.admittance, self.params.robot
        )
        self._laser_pose_base = {
            "scan": planar_pose_of(self.robot_model.frame_pose_base(np.zeros(6), "laser"))
        }
        if "rear_laser" in self.robot_model.frame_names:
            rear = self.robot_model.frame_pose_base(np.zeros(6), "rear_laser")
            self._laser_pose_base["rear_scan"] = planar_pose_of(rear)
        # ft_sensor, board and board_end are fixed to the grasp (fixed URDF joints after wrist 3):
        # one forward kinematics of the grasp per cycle gives them all.
        T_base_grasp0 = self.robot_model.frame_pose_base(np.zeros(6), "grasp")
        self._T_grasp = {
            frame: np.linalg.inv(T_base_grasp0) @ self.robot_model.frame_pose_base(np.zeros(6), frame)
            for frame in ("ft_sensor", "board", "board_end")
        }
        # the board-and-arm cover's fixed arguments (_cover_board_and_arm; these groups of the
        # parameters never change at run time: change_params)
        fp, robot, mount = self.params.field_model, self.params.robot, self.params.robot.arm_mount_xyz_m
        self._cover_constants = (
            self._T_grasp["board"], float(robot.board_length_m), float(fp.board_width_m),
            float(mount[0]), float(mount[1]), float(self.params.safety.arm_half_width_m),
            float(fp.human_offset_m), float(fp.human_mask_radius_m))
        half_extents = footprint_half_extents(self.params.costmap.footprint_m)
        self.safety_filter: SafetyFilter | None = None
        if self.params.safety.enabled:
            self.safety_filter = SafetyFilter(self.params.safety, self.params.limits, half_extents)
        self.limiter = CommandLimiter(self.params.limits, self.params.ik.limit_margin_rad)
        self._joint_lower_rad = np.asarray(self.params.limits.joint_lower_rad, dtype=np.float64)
        self._joint_upper_rad = np.asarray(self.params.limits.joint_upper_rad, dtype=np.float64)
        self._scan_points_odom: dict[str, FloatArray] = {}
        self._filter_points_odom: FloatArray = no_points()
        # obstacle.scan_ingest = after_commands: the last cycle's scans, ingested by
        # ingest_pending() (or first thing in the next step); a failure there, reported next cycle.
        # worker: ingest_pending() hands them to a background thread (started at its first use),
        # which everything that reads or forgets the obstacles waits for (_wait_for_ingest).
        self._defer_scans = self.params.obstacle.scan_ingest in ("after_commands", "worker")
        self._in_worker = self.params.obstacle.scan_ingest == "worker"
        self._worker: IngestWorker | None = None
        self._pending_scans: tuple[ControllerInputs, list[InputFault], FloatArray | None] | None = None
        self._deferred_fault: InputFault | None = None
        # The obstacle model by name (obstacles/registry.py); the safety filter reads its points.
        self.obstacles: ObstacleModel = make_obstacle_model(
            self.params.obstacle.model,
            ModelContext(
                params=self.params,
                half_extents_m=half_extents,
                T_grasp_board=self._T_grasp["board"],
                T_grasp_board_end=self._T_grasp["board_end"],
                keep_points=self.safety_filter is not None,
                display_costmap=display_costmap,
            ),
        )
        fp = self.params.field_model
        self._scan_fusion = {
            name: ScanFusion(fp.beam_window, fp.beam_edge_m, fp.fusion_gate_m, fp.fusion_alpha,
                             fp.fusion_alpha_close)
            for name in self._laser_pose_base
        }
        self._enabled = True
        self._tare_requested = False
        self._last_scan_stamp_s: float | None = None
        self._last_rear_scan_stamp_s: float | None = None  # None: no rear LIDAR heard from yet
        self._last_t_s: float | None = None
        # the front scan's beam count, once two scans in a row agreed on it (a scan with another
        # count is then invalid input); the first count seen waits for the second scan
        self._expected_beams: int | None = None
        self._beams_seen: int | None = None
        self._last_target: FloatArray | None = None
        self._last_good_q_arm: FloatArray | None = None  # the last valid joint measurement
        self._hold_q_arm: FloatArray | None = None  # what a fault stop holds when joints are bad
        self._cycle_q_arm: FloatArray | None = None
        self._virtual_state_synced = False
        self._ramp: ParameterRamp | None = None
        self._ramp_t0_s: float | None = None

    @property
    def costmap(self) -> Costmap:
        """The obstacle model's local costmap (the thesis force reads it): with
        ``costmap.map_latency_cycles = 1`` (default) the map of the scans up to the previous cycle
        (:mod:`loadshare.costmap.updater`)."""
        self._wait_for_ingest()
        return self.obstacles.costmap

    def close(self) -> None:
        """Stop the costmap's update thread and the scan ingest's worker (also done when the
        controller is garbage-collected)."""
        self._wait_for_ingest()
        if self._worker is not None:
            self._worker.close()
            self._worker = None
        self.obstacles.close()

    # ------------------------------------------------------------------ requests
    def tare(self, wrench_ft: FloatArray | None = None, q_arm: FloatArray | None = None) -> None:
        """Tare the F/T sensor (call with nobody pushing or pulling the object).

        Args:
            wrench_ft: (6,) the zero reading (e.g. the mean of a still period); None tares with the
                next cycle's reading.
            q_arm: (6,) the arm joints during that reading (needed with ``wrench_ft``).
        """
        if wrench_ft is None:
            self._tare_requested = True
            return
        if q_arm is None:
            raise InputError(
                "tare: q_arm must be given with wrench_ft (the payload weight depends on it)"
            )
        T_base_ft = self.robot_model.frame_pose_base(
            np.asarray(q_arm, dtype=np.float64), "ft_sensor"
        )
        self.wrench_pipeline.tare(np.asarray(wrench_ft, dtype=np.float64), T_base_ft[:3, :3])
        self._tare_requested = False

    def enable(self, enabled: bool = True) -> None:
        """Enable or disable; disabled, the controller commands zero and holds the arm."""
        if enabled and not self._enabled:
            self.admittance.reset()
            if self.variable is not None:
                self.variable.reset()
            self.wrench_pipeline.reset()
        self._enabled = enabled

    @property
    def enabled(self) -> bool:
        """Whether the controller commands motion."""
        return self._enabled

    def reset(self) -> None:
        """Return every learned expectation to new: the virtual state, the filters, the map, the
        clock, the scans' stamps and beam count, the rear LIDAR's presence and the streamed target.

        Kept: the F/T bias, the enable flag, and the last command (the limits keep holding against
        what was last commanded, so a reset never makes the command jump).
        """
        self._wait_for_ingest()
        self.admittance.reset()
        if self.variable is not None:
            self.variable.reset()
        self.wrench_pipeline.reset()
        self._forget_obstacles()
        self._last_scan_stamp_s = None
        self._last_rear_scan_stamp_s = None
        self._last_t_s = None
        self._expected_beams = None
        self._beams_seen = None
        self._last_target = None
        self._hold_q_arm = None
        self._virtual_state_synced = False

    def change_params(self, params: ControllerParams, ramp_s: float = 1.0) -> None:
        """Change the admittance parameters at run time, blended over ``ramp_s`` (never a jump).

        The virtual state carries over and every intermediate set is checked for stability at the
        configured rate before the ramp starts.

        Raises:
            ParameterError: a group other than ``admittance`` differs (those need a new controller),
                or an intermediate set is unstable (naming the field).
        """
        for f in dataclasses.fields(params):
            if f.name != "admittance" and getattr(params, f.name) != getattr(self.params, f.name):
                raise ParameterError(
                    f.name, "changed", "only the admittance group can change at run time"
                )
        self._ramp = ParameterRamp(self.params, params, ramp_s)
        self._ramp_t0_s = None

    def _advance_ramp(self, t_s: float) -> None:
        assert self._ramp is not None
        if self._ramp_t0_s is None:
            self._ramp_t0_s = t_s
        duration = self._ramp.duration_s
        fraction = 1.0 if duration <= 0.0 else (t_s - self._ramp_t0_s) / duration
        blended = self._ramp.at_fraction(fraction)
        if blended.admittance != self.params.admittance:
            state = self.admittance.state
            self.admittance = TwoMassAdmittance(blended.admittance)
            self.admittance.set_state(state)
            if self.variable is not None:
                self.variable.set_params(blended.admittance)
            self.params = blended
            self.p_eq_base, self.R_eq_base = equilibrium_pose_base(
                self.params.admittance, self.params.robot
            )
        if fraction >= 1.0:
            self._ramp = None

    # ------------------------------------------------------------------ the cycle
    def step(self, inputs: ControllerInputs, dt_s: float) -> ControllerCommands:
        """Run one control cycle.

        Args:
            inputs: the latest sensor data; ``inputs.scan`` is None when no new scan arrived.
            dt_s: measured time since the previous cycle [s]; clamped to [dt_min_s, dt_max_s] (the
                nominal period when not finite) for every integration and limit of the cycle.

        Returns:
            Commands that are always finite and within every limit: on any fault a controlled stop
            (decelerate within the limits, then hold) with the fault named in the status. The step
            never raises on sensor data: an exception inside the cycle is itself a fault
            (``invalid_input controller``, the exception named in the message).
        """
        dt = finite_float(dt_s)
        if dt is None:
            dt = self.params.dt_s  # a broken clock is not a reason to integrate garbage
        dt_used = min(max(dt, self.params.admittance.dt_min_s), self.params.admittance.dt_max_s)
        self._cycle_q_arm = None  # this cycle's valid joint measurement, once checked
        self._wait_for_ingest()  # (scan_ingest = worker) the previous cycle's scans are in
        self._ingest_now()  # the previous cycle's scans, when its caller did not hand them on
        try:
            return self._cycle(inputs, dt, dt_used)
        except Exception as exc:  # every failure inside the cycle is a fault
            return self._internal_fault(inputs, exc, dt_used)

    def ingest_pending(self) -> None:
        """With ``obstacle.scan_ingest = after_commands``: feed the last step's new scans to the
        obstacle model and the safety layer now, after its commands went out. With ``worker``:
        hand them to the ingest's background thread and return at once; the next :meth:`step`
        (and :meth:`reset`, :attr:`costmap`, :meth:`close`, :meth:`wait_for_ingest`) waits for it,
        so the results are ``after_commands``'s to the bit.

        A ROS node calls it right after publishing; otherwise the next :meth:`step` runs it first,
        so no scan is lost and the result is the same. Nothing to do: returns at once (always so
        with ``in_cycle``). Never raises: a failure forgets the obstacles, as a failure inside the
        cycle does, and the next step stops with it named.
        """
        if self._pending_scans is None:
            return
        if not self._in_worker:
            self._ingest_now()
            return
        if self._worker is None:
            self._worker = IngestWorker()
            weakref.finalize(self, self._worker.close)
        self._worker.submit(self._ingest_now)

    def wait_for_ingest(self) -> None:
        """Return once a scan ingest handed to the worker (``scan_ingest = worker``) is done: after
        it the obstacle model (``obstacles``) and the safety layer's points may be read."""
        self._wait_for_ingest()

    def _wait_for_ingest(self) -> None:
        if self._worker is not None:
            try:
                self._worker.wait()
            except Exception as exc:  # (the job never raises; should it, the next step stops)
                self._note_ingest_failure(exc)

    def _ingest_now(self) -> None:
        """The pending scans into the model, here and now (never raises)."""
        pending, self._pending_scans = self._pending_scans, None
        if pending is None:
            return
        try:
            self._ingest_scans(*pending)
        except Exception as exc:
            self._note_ingest_failure(exc)

    def _note_ingest_failure(self, exc: Exception) -> None:
        """A failed ingest: the obstacles are forgotten and the next step stops with it named."""
        message = " ".join(f"scan ingest failed: {type(exc).__name__}: {exc}".split())
        self._deferred_fault = InputFault(StatusCode.INVALID_INPUT, "controller", message[:300])
        with contextlib.suppress(Exception):
            self._forget_obstacles()

    def _forget_obstacles(self) -> None:
        """Forget the obstacle model's map and memory, the safety layer's fused scans and points."""
        self.obstacles.reset()
        for fusion in self._scan_fusion.values():
            fusion.reset()
        self._scan_points_odom = {}
        self._filter_points_odom = no_points()
        self._pending_scans = None

    def _internal_fault(
        self, inputs: ControllerInputs, exc: Exception, dt_used: float
    ) -> ControllerCommands:
        """A controlled stop for an exception inside the cycle; the next cycle starts afresh."""
        message = " ".join(f"controller step failed: {type(exc).__name__}: {exc}".split())
        fault = InputFault(StatusCode.INVALID_INPUT, "controller", message[:300])
        # Whatever the failed cycle left half-done (a costmap update, the virtual state) is
        # discarded; the map is rebuilt from the next scans (unknown space is slow meanwhile).
        with contextlib.suppress(Exception):  # the stop below must still be commanded
            self._forget_obstacles()
        return self._stop(inputs, [fault], dt_used)

    def _cycle(self, inputs: ControllerInputs, dt_s: float, dt_used: float) -> ControllerCommands:
        """The cycle proper (:meth:`step` with ``dt_s`` finite and ``dt_used`` clamped)."""
        joint_range = (self._joint_lower_rad, self._joint_upper_rad)
        faults = check_inputs(inputs, self.params.watchdog, self._expected_beams, joint_range)
        if not any(f.input in ("joints", "clock") for f in faults):  # (no clock: nothing checked)
            self._cycle_q_arm = np.asarray(inputs.joints.positions_rad, dtype=np.float64)
            self._last_good_q_arm = self._cycle_q_arm
        # the grasp at the measured arm (None: no valid joints; the model masks nobody then)
        T_base_grasp = (
            None
            if self._cycle_q_arm is None
            else self.robot_model.frame_pose_base(self._cycle_q_arm, "grasp")
        )
        faults += self._scan_staleness(inputs, faults)
        t_s = finite_float(inputs.t_s)
        if t_s is not None and self._last_t_s is not None and t_s < self._last_t_s:
            # first: a clock that went back makes every stamp look like the future
            faults.insert(
                0,
                InputFault(
                    StatusCode.INVALID_INPUT,
                    "clock",
                    f"t_s = {t_s:.4f}: must not go back from {self._last_t_s:.4f}",
                ),
            )
        if self._deferred_fault is not None:  # the previous cycle's scans failed to go in
            faults.insert(0, self._deferred_fault)
            self._deferred_fault = None
        # The model starts its cycle first (the thesis costmap publishes the map of the previous
        # cycle's scans, one cycle late: loadshare.costmap.updater); this cycle's scans then go
        # to it, now or, deferred, after the commands. A good scan is never lost, even in a cycle
        # that stops for another input.
        self.obstacles.start_cycle()
        if self._defer_scans:
            self._pending_scans = (inputs, list(faults), T_base_grasp)
        else:
            self._ingest_scans(inputs, faults, T_base_grasp)
        if faults:
            return self._stop(inputs, faults, dt_used)
        self._last_t_s = float(inputs.t_s)
        self._hold_q_arm = None  # a fault stop from now on starts from this cycle's target

        assert self._cycle_q_arm is not None and T_base_grasp is not None  # no joints fault
        q_arm = self._cycle_q_arm
        pose_odom = np.asarray(inputs.odometry.pose_odom, dtype=np.float64)
        T_base_ft = T_base_grasp @ self._T_grasp["ft_sensor"]
        wrench_ft = np.asarray(inputs.wrench.wrench_ft, dtype=np.float64)
        if not self._virtual_state_synced:
            # Start (or resume) the virtual system where the arm really is, so nothing jumps.
            self.admittance.reset(self.measured_x_error(q_arm))
            self._virtual_state_synced = True
        if self._ramp is not None:
            self._advance_ramp(float(inputs.t_s))
        if self._tare_requested:
            if self.wrench_pipeline.saturated(wrench_ft):
                # A bias from a saturated reading would be wrong: stop, keep the request pending.
                refused = InputFault(
                    StatusCode.FT_SATURATED,
                    "wrench",
                    "wrench: tare refused, the F/T reading is beyond the sensor range",
                )
                return self._stop(inputs, [refused], dt_used)
            self.wrench_pipeline.tare(wrench_ft, T_base_ft[:3, :3])
            self._tare_requested = False
        wres = self.wrench_pipeline.process(
            wrench_ft, T_base_ft[:3, :3], T_base_ft[:3, 3] - T_base_grasp[:3, 3], dt_used
        )

        wrench_obs = np.zeros(3)
        blocked = False
        clearance_m: float | None = None  # the model's, for the variable admittance
        if self.params.obstacle.enabled:
            ostep = self.obstacles.step(pose_odom, wres.wrench_grasp, dt_used, T_base_grasp)
            wrench_obs, blocked, clearance_m = ostep.wrench_obs, ostep.blocked, ostep.clearance_m

        if wres.saturated:
            saturated = InputFault(
                StatusCode.FT_SATURATED, "wrench", "wrench: F/T reading beyond the sensor range"
            )
            return self._stop(inputs, [saturated], dt_used)
        if not self._enabled:
            return self._stop(inputs, [InputFault(StatusCode.DISABLED, "", "disabled")], dt_used)

        if self.variable is not None:  # the scheduled base damping (variable_admittance.py)
            ares = self.variable.step(
                self.admittance,
                wres.wrench_grasp,
                wrench_obs,
                dt_s,
                pose_odom,
                np.asarray(inputs.odometry.twist_base, dtype=np.float64),
                clearance_m,
            )
        else:
            ares = self.admittance.step(wres.wrench_grasp, wrench_obs, dt_s)  # reports its clamping
        safety = self.params.safety
        # one compiled call (_controller_kernels.desired_pose_error), the floats of the Python
        done, x_error, twist_ee_rel, pose_error = desired_pose_error(
            ares.x_error, ares.twist_ee_rel_des, float(safety.max_ee_offset_m),
            float(safety.max_ee_angle_rad), self.p_eq_base, self.R_eq_base, T_base_grasp
        )
        if not done:  # something not finite: the Python steps raise, naming it
            x_error, twist_ee_rel, pose_error = self._desired_pose_error_in_python(
                ares.x_error, ares.twist_ee_rel_des, T_base_grasp
            )
        twist_base_des = ares.twist_base_des
        # The model's cap (field: never-seen space is unknown, not free, and moving toward it is slow).
        cap = self.obstacles.speed_cap_mps(
            pose_odom, twist_base_des, inputs.t_s, self.params.limits.base_speed_mps
        )
        speed = math.hypot(twist_base_des[0], twist_base_des[1])
        if speed > cap:
            twist_base_des = np.array(
                [
                    twist_base_des[0] * cap / speed,
                    twist_base_des[1] * cap / speed,
                    twist_base_des[2],
                ]
            )
        # ... and so is turning the footprint's corners into it (a rear corner sweeps ω·r).
        w_cap = self.obstacles.yaw_rate_cap_radps(
            pose_odom, float(twist_base_des[2]), inputs.t_s, self.params.limits.base_yaw_rate_radps
        )
        if abs(twist_base_des[2]) > w_cap:
            twist_base_des = np.array(
                [twist_base_des[0], twist_base_des[1], math.copysign(w_cap, twist_base_des[2])]
            )
        # (every input a finite float64 array built above: the checks of ik.solve hold)
        ik = self.ik.solve_checked(q_arm, twist_base_des, twist_ee_rel, dt_used, pose_error)

        # Hard safety layer, independent of the obstacle force: the base can always stop before d_stop.
        status = _BLOCKED if blocked else _OK
        twist_safe, safety_scale = ik.twist_base, ik.scale
        if self.safety_filter is not None:
            if safety.cover_board_and_arm:
                points_base = self._cover_board_and_arm(T_base_grasp, pose_odom)
            else:
                points_base = self._obstacle_points_base(pose_odom)
            # (the filter's input checks hold by construction here: a float64 (3,) twist, the
            # (N, 2) points built above, the clamped dt, the limiter's finite last command)
            sres = self.safety_filter.filter_checked(
                ik.twist_base, points_base, dt_used, self.limiter.previous_twist
            )
            twist_safe, safety_scale = sres.twist_base, ik.scale * sres.scale
            if sres.state != "ok" and not blocked:
                status = _FILTER_STATUS.get(sres.state) or _FILTER_STATUS.setdefault(
                    sres.state, Status(code=sres.status_code, message=f"safety filter: {sres.state}")
                )
        # Every command within the Ridgeback and UR10 limits (one factor per vector, acceleration too).
        # the IK's own Jacobian of the grasp at this q_arm (its arm columns): no second Pinocchio call
        assert ik.jacobian_base is not None  # TaskPriorityIK.solve always returns it
        J_grasp = ik.jacobian_base[:, 3:]
        lc = self.limiter.limit(twist_safe, ik.joint_velocities_radps, q_arm, dt_used, J_grasp)
        held = ares.twist_base_des
        if self.safety_filter is not None:
            # Anti-windup: the virtual base follows what the filter and the limits let through.
            held = self.admittance.back_calculate_base(
                lc.twist_base, safety.windup_bound_mps, safety.windup_bound_radps
            )

        # Stream positions from the previous target, not from the (older) measured joints, so a
        # position-tracking arm is not handed a target that lags by the joint-state latency; the
        # lead over the measurement is bounded so a blocked arm does not wind the target up.
        prev = self._last_target if self._last_target is not None else q_arm
        lead = _MAX_TARGET_LEAD_RAD
        # np.minimum(np.maximum(·)) is np.clip to the bit, without its overhead
        target = np.minimum(
            np.maximum(prev + dt_used * lc.joint_velocities_radps, q_arm - lead), q_arm + lead
        )
        target = np.minimum(np.maximum(target, self._joint_lower_rad), self._joint_upper_rad)
        self._last_target = target
        damping_base, tank_j = self._variable_signals()
        signals = ControllerSignals(
            wrench_ext=wres.wrench_grasp,
            wrench_obs=wrench_obs,
            twist_base_virtual=ares.twist_base_des,
            twist_base_virtual_held=held,
            twist_ee_virtual=twist_ee_rel,
            x_error=x_error,
            dt_s=ares.dt_s,
            dt_clamped=ares.dt_clamped,
            safety_scale=safety_scale,
            damping_base=damping_base,
            tank_energy_j=tank_j,
        )
        return ControllerCommands(
            twist_base=lc.twist_base,
            joint_velocities_radps=lc.joint_velocities_radps,
            joint_positions_target_rad=target,
            status=status,
            signals=signals,
        )

    def _desired_pose_error_in_python(
        self, x_error: FloatArray, twist_ee_rel_des: FloatArray, T_base_grasp: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The desired grasp pose's error step by step: (the bounded X_error, the bounded relative
        EE twist, the pose error (p_des − p_grasp, log(R_des R_graspᵀ))). The floats of
        ``desired_pose_error``; it raises on what is not finite, naming it."""
        safety = self.params.safety
        # The EE offset from X_eq stays inside the arm's workspace (the virtual EE slides along it).
        bounded = bound_ee_offset(
            x_error, twist_ee_rel_des, safety.max_ee_offset_m, safety.max_ee_angle_rad
        )
        # Desired relative grasp pose from the virtual state: X_des = X_eq ⊕ X_error.
        p_des = self.p_eq_base + bounded.x_error[:3]
        R_des = matrix_from_rotvec(bounded.x_error[3:]) @ self.R_eq_base
        pose_error = np.concatenate(
            [p_des - T_base_grasp[:3, 3], rotvec_from_matrix(R_des @ T_base_grasp[:3, :3].T)]
        )
        return bounded.x_error, bounded.twist_ee_rel, pose_error

    def _obstacle_points_base(self, pose_odom: FloatArray) -> FloatArray:
        """Obstacle points for the safety filter (gathered per scan in odom), in base_link."""
        pts = self._filter_points_odom
        c, s = math.cos(pose_odom[2]), math.sin(pose_odom[2])
        out = np.empty_like(pts)  # (pts − p) @ [[c, −s], [s, c]], numpy's rounding, compiled
        points_in_frame(pts, float(pose_odom[0]), float(pose_odom[1]), c, -s, s, c, out)
        return out

    def _gather_filter_points(self, known_odom: FloatArray) -> None:
        """The fused memory's points plus the latest scans' novel hits (safety/scan_points.py)."""
        parts = [known_odom, *self._scan_points_odom.values()]
        self._filter_points_odom = np.vstack(parts)

    def measured_x_error(self, q_arm: FloatArray) -> FloatArray:
        """X_error (6.5) of the measured arm configuration [m, rad], base_link axes."""
        return x_error_from_poses(
            self.robot_model.frame_pose_base(q_arm, "grasp"), self.p_eq_base, self.R_eq_base
        )

    # ------------------------------------------------------------------ helpers
    def _cover_board_and_arm(self, T_base_grasp: FloatArray, pose_odom: FloatArray) -> FloatArray:
        """Give the filter this cycle's board and arm rectangles; the filter's points in
        ``base_link`` without the partner's.

        The board runs ``board_length_m`` along the grasp's x axis, ``board_width_m`` wide; the arm
        is a rectangle ``2·arm_half_width_m`` wide from the arm mount to the grasp. Obstacles are
        vertical prisms (a LIDAR point stands for everything above it). Points near the partner,
        who holds the board's far end, are the partner's and are dropped (the field's human mask).
        One compiled call (``_controller_kernels.cover_board_and_arm``), then the filter's table.

        Returns:
            The points without the partner's (N', 2), base_link [m].
        """
        assert self.safety_filter is not None
        x, y, yaw = pose_odom.tolist()
        points_base, shapes = cover_board_and_arm(
            self._filter_points_odom, x, y, math.cos(yaw), math.sin(yaw), T_base_grasp,
            *self._cover_constants)
        # a point under the board's outline is an obstacle lower than the board (a prism as tall
        # would be in contact): it is not the board's to avoid
        self.safety_filter.set_extra_shapes(shapes, _BOARD_AND_ARM_ABOVE_INSIDE)
        return points_base

    def _ingest_scans(
        self, inputs: ControllerInputs, faults: list[InputFault], T_base_grasp: FloatArray | None
    ) -> None:
        """Feed every valid new scan to the obstacle model and the safety layer.

        The field memory and the safety layer read the fused scans (safety/scan_points.py), the
        costmap the raw ones.
        """
        if any(f.input in ("odometry", "clock") for f in faults):
            return
        bad = {f.input for f in faults}
        fresh = [
            (name, scan)
            for name, scan in (("scan", inputs.scan), ("rear_scan", inputs.rear_scan))
            if scan is not None and name not in bad and name in self._laser_pose_base
        ]
        if not fresh:
            return
        pose_odom = np.asarray(inputs.odometry.pose_odom, dtype=np.float64)
        c, s = math.cos(pose_odom[2]), math.sin(pose_odom[2])
        fp = self.params.field_model
        observations = []
        for name, scan in fresh:
            lp = self._laser_pose_base[name]
            xy = pose_odom[:2] + np.array([c * lp[0] - s * lp[1], s * lp[0] + c * lp[1]])
            pose_laser = np.array([xy[0], xy[1], pose_odom[2] + lp[2]])
            observations.append(
                ScanObservation(name, scan, lp, pose_laser, self._fusion_of(name, scan, pose_laser))
            )
        self.obstacles.ingest_scans(observations, pose_odom, T_base_grasp)
        if self.safety_filter is not None:  # only the filter reads the scans' points
            known = self.obstacles.points_odom
            window = 0 if fp.fusion_gate_m > 0.0 else fp.beam_window  # fused scans are smoothed
            for o in observations:
                self._scan_points_odom[o.name] = novel_scan_points(
                    o.fused, o.laser_pose_odom, known, window, fp.beam_edge_m,
                    self.params.safety.novelty_margin_m,
                )
            self._gather_filter_points(known)
        for name, scan in fresh:
            if name == "scan":
                self._last_scan_stamp_s = float(scan.stamp_s)
                if self._expected_beams is None:
                    # One scan is not an expectation: a plausible but wrong first scan after a
                    # start or a reset would otherwise have every real scan refused until the
                    # next reset. Two in a row with one count set it.
                    beams = int(np.asarray(scan.ranges_m).size)
                    if beams == self._beams_seen:
                        self._expected_beams = beams
                    self._beams_seen = beams
            else:
                self._last_rear_scan_stamp_s = float(scan.stamp_s)

    def _fusion_of(
        self, name: str, scan: ScanInput, pose_laser_odom: FloatArray
    ) -> Callable[[], ScanInput]:
        """The fusion of ``scan`` into its LIDAR's previous ones, to run when first read."""
        if self.params.field_model.fusion_gate_m <= 0.0:
            return lambda: scan
        fusion = self._scan_fusion[name]
        return lambda: fusion.fuse(scan, pose_laser_odom)

    def _scan_staleness(
        self, inputs: ControllerInputs, faults: list[InputFault]
    ) -> list[InputFault]:
        """Age faults of the scans in a cycle that brings none.

        The front scan is required from the start. The rear scan is optional, but once a rear
        LIDAR has been heard from it is watched like the front one: a rear sensor that goes silent
        is a fault (a controlled stop), not a silent loss of coverage behind the robot.
        """
        out: list[InputFault] = []
        timeout = self.params.watchdog.scan_timeout_s
        watched = (
            ("scan", inputs.scan, self._last_scan_stamp_s, True),
            ("rear_scan", inputs.rear_scan, self._last_rear_scan_stamp_s, False),
        )
        if any(f.input == "clock" for f in faults):
            return out  # no clock, no age
        for name, scan, last_stamp_s, required in watched:
            if scan is not None or any(f.input == name for f in faults):
                continue
            if last_stamp_s is None:
                if required:
                    out.append(InputFault(StatusCode.STALE_INPUT, name, f"{name}: none received yet"))
                continue
            age = inputs.t_s - last_stamp_s
            if age > timeout:
                out.append(
                    InputFault(
                        StatusCode.STALE_INPUT,
                        name,
                        f"{name} is {age:.3f} s old: must be at most {timeout:.3f} s",
                    )
                )
        return out

    def _stop(
        self, inputs: ControllerInputs, faults: list[InputFault], dt_s: float
    ) -> ControllerCommands:
        """Controlled stop, report the worst fault.

        The arm's hold target is the measured arm when the joint measurement is valid; otherwise
        the previous fault cycle's target, the last streamed target, or the last valid measurement
        (never a made-up configuration), advanced by the decelerating joint velocities. Only
        with no valid joint state ever is it the nominal arm configuration; adapters should not
        forward a hold before their first joint state.
        """
        worst = min(faults, key=lambda f: _FAULT_ORDER.index(f.code))
        names = tuple(sorted({f.input for f in faults if f.code == worst.code and f.input}))
        status = Status(
            code=worst.code,
            inputs=names,
            message=worst.message,
            faults=tuple(sorted({str(f.code) for f in faults})),
        )
        hold = self._hold_target(inputs, faults)
        self._last_target = None  # resume streaming from the measurement
        self._virtual_state_synced = False
        # A controlled stop: decelerate from the previous command within the limits, then hold.
        lc = self.limiter.stop(dt_s)
        qdot = self._within_tool_speed(hold, lc.twist_base, lc.joint_velocities_radps)  # hold: measured
        target = joint_targets(hold, qdot, dt_s, self.params.limits)
        # Without a valid measurement the target follows the decelerating arm (the executed
        # command), so it never lags the arm by the braking distance.
        self._hold_q_arm = target
        damping_base, tank_j = self._variable_signals()
        return ControllerCommands(
            twist_base=lc.twist_base,
            joint_velocities_radps=qdot,
            joint_positions_target_rad=target,
            status=status,
            signals=ControllerSignals(damping_base=damping_base, tank_energy_j=tank_j),
        )

    def _within_tool_speed(
        self, q_arm: FloatArray, twist_base: FloatArray, qdot: FloatArray
    ) -> FloatArray:
        """The stop's joint rates, scaled into the tool speed at ``q_arm`` (it ranks above the
        acceleration limit, as in the normal path): decelerating from a command that was within
        the tool speed at the previous configuration may exceed it at this one."""
        if not qdot.any() or self._cycle_q_arm is None:  # the tool speed needs a measured arm
            return qdot
        J_lin = self.robot_model.arm_jacobian_base(q_arm, "grasp")[:3]
        tool = float(np.linalg.norm(J_lin @ qdot))
        limit = self.params.limits.tool_speed_mps
        if tool <= limit:
            return qdot
        scaled = qdot * (limit / tool)
        self.limiter.reset(twist_base, scaled)  # the limits go on from what is commanded
        return scaled

    def _hold_target(self, inputs: ControllerInputs, faults: list[InputFault]) -> FloatArray:
        """(6,) [rad] the joint configuration a fault stop holds (see :meth:`_stop`)."""
        if self._cycle_q_arm is not None:
            return self._cycle_q_arm
        for candidate in (self._hold_q_arm, self._last_target, self._last_good_q_arm):
            if candidate is not None:
                return candidate
        return self.robot_model.nominal_arm_configuration()

    def _variable_signals(self) -> tuple[FloatArray, float]:
        """The base damping in use [N·s/m, N·s/m, N·m·s/rad] and the tank level [J] (issue 14)."""
        if self.variable is None:
            return np.asarray(self.params.admittance.damping_base)[[0, 1, 5]], 0.0
        return self.variable.damping_base, self.variable.tank_energy_j


