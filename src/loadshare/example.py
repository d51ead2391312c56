"""The simulator-free example: the controller pulled straight at a box on synthetic inputs.

A constant pull along the robot's x acts at the grasp; the kinematic plant of
:mod:`loadshare.synthetic` follows the commands exactly and an analytic LIDAR sees one 0.356 m box
ahead. The obstacle force of the thesis costmap stops the robot in front of the box while the pull
persists (thesis §7.2.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from loadshare.controller import Controller
from loadshare.params import ControllerParams
from loadshare.synthetic import Box2D, SyntheticBench


@dataclass(frozen=True)
class ExampleResult:
    """What the example prints."""

    duration_s: float
    distance_m: float
    final_base_speed_mps: float
    final_clearance_m: float
    final_f_obs_x_n: float
    final_f_ext_x_n: float
    statuses: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        """Plain form for JSON."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def frontal_pull_example(
    params: ControllerParams | None = None,
    pull_n: float = 6.0,
    box_x_m: float = 2.5,
    duration_s: float = 25.0,
    scan_rate_hz: float = 40.0,
) -> ExampleResult:
    """Pull the robot at ``pull_n`` along x toward a box whose centre is ``box_x_m`` ahead.

    Returns:
        Distance travelled, final speed (mean of the last second), clearance base ↔ box, forces.
    """
    controller = Controller(params)
    dt = controller.params.dt_s
    bench = SyntheticBench(
        model=controller.robot_model,
        boxes=[Box2D((box_x_m, 0.0), (0.356, 0.356))],
        payload=controller.params.wrench,
    )
    bench.q_arm = controller.robot_model.nominal_arm_configuration()
    controller.tare()
    steps = round(duration_s / dt)
    speeds: list[float] = []
    statuses: set[str] = set()
    last_scan = -1
    commands = None
    for k in range(steps):
        if k == 10:
            bench.wrench_human_grasp = np.array([pull_n, 0.0, 0.0, 0.0, 0.0, 0.0])
        scan_index = int(bench.t_s * scan_rate_hz)
        commands = controller.step(bench.inputs(with_scan=scan_index != last_scan), dt)
        last_scan = scan_index
        statuses.add(str(commands.status))
        bench.apply(commands.twist_base, commands.joint_velocities_radps, dt)
        speeds.append(float(np.hypot(*commands.twist_base[:2])))
    assert commands is not None
    last_second = speeds[-round(1.0 / dt) :]
    return ExampleResult(
        duration_s=steps * dt,
        distance_m=float(np.hypot(*bench.pose_odom[:2])),
        final_base_speed_mps=float(np.mean(last_second)),
        final_clearance_m=bench.footprint_clearance_m(),
        final_f_obs_x_n=float(commands.signals.wrench_obs[0]),
        final_f_ext_x_n=float(commands.signals.wrench_ext[0]),
        statuses=tuple(sorted(statuses)),
    )
