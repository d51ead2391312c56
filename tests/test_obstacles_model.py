"""The obstacle-model interface: a third model is one class and one registration.

The controller never asks which model it has (obstacles/model.py); these tests register a trivial
model, a constant push with a fixed remembered wall, and check that every part of the interface
reaches the commands: the wrench through the admittance, the speed cap, the points through the
safety filter, the scans in and the reset.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence

import numpy as np
import pytest

from loadshare.controller import Controller
from loadshare.costmap import Costmap
from loadshare.errors import ParameterError
from loadshare.io_types import FloatArray, StatusCode
from loadshare.obstacles.model import ModelContext, ObstacleModel, ObstacleStep, ScanObservation
from loadshare.obstacles.registry import (
    make_obstacle_model,
    obstacle_model_names,
    register_obstacle_model,
    unregister_obstacle_model,
)
from loadshare.params import ControllerParams, ObstacleParams, SafetyParams
from loadshare.synthetic import SyntheticBench

PUSH_N = 4.0  # [N] the constant model's F_obs along -x of base_link


class ConstantModel:
    """F_obs = (−PUSH_N, 0, 0) always, an optional speed cap, and an optional fixed wall."""

    speed_cap = np.inf  # [m/s]
    wall_x_odom: float | None = None  # [m] a remembered wall across the path at this x

    def __init__(self, context: ModelContext) -> None:
        self._costmap = Costmap(context.params.costmap)
        self.scans_seen = 0
        self.resets = 0
        ConstantModel.last = self

    @property
    def costmap(self) -> Costmap:
        return self._costmap

    @property
    def points_odom(self) -> FloatArray:
        if self.wall_x_odom is None:
            return np.zeros((0, 2))
        y = np.linspace(-1.5, 1.5, 61)
        return np.column_stack([np.full_like(y, self.wall_x_odom), y])

    def start_cycle(self) -> None:
        pass

    def ingest_scans(
        self,
        scans: Sequence[ScanObservation],
        pose_odom: FloatArray,
        T_base_grasp: FloatArray | None,
    ) -> None:
        self.scans_seen += len(scans)

    def step(
        self, pose_odom: FloatArray, wrench_ext: FloatArray, dt_s: float, T_base_grasp: FloatArray
    ) -> ObstacleStep:
        return ObstacleStep(np.array([-PUSH_N, 0.0, 0.0]))

    def speed_cap_mps(
        self, pose_odom: FloatArray, twist_base: FloatArray, t_s: float, max_speed_mps: float
    ) -> float:
        return self.speed_cap

    def yaw_rate_cap_radps(
        self, pose_odom: FloatArray, yaw_rate_radps: float, t_s: float, max_yaw_rate_radps: float
    ) -> float:
        return max_yaw_rate_radps

    def reset(self) -> None:
        self.resets += 1

    def close(self) -> None:
        pass


@pytest.fixture
def constant_model() -> Iterator[type[ConstantModel]]:
    register_obstacle_model("constant", ConstantModel)
    try:
        yield ConstantModel
    finally:
        unregister_obstacle_model("constant")
        ConstantModel.speed_cap = np.inf
        ConstantModel.wall_x_odom = None


def _params(safety: bool = False) -> ControllerParams:
    # the base's footprint only (the board and arm rectangles off): the wall is the base's to meet
    p = ControllerParams(
        obstacle=ObstacleParams(model="constant"),
        safety=SafetyParams(enabled=safety, cover_board_and_arm=False),
    )
    variable = dataclasses.replace(p.admittance.variable, enabled=False)  # constant gains
    return dataclasses.replace(p, admittance=dataclasses.replace(p.admittance, variable=variable))


def _pull(controller: Controller, seconds: float, pull_n: float) -> tuple[SyntheticBench, list]:
    bench = SyntheticBench(model=controller.robot_model, payload=controller.params.wrench)
    bench.q_arm = controller.robot_model.nominal_arm_configuration()
    controller.tare()
    dt = controller.params.dt_s
    cmds = []
    for k in range(round(seconds / dt)):
        if k == round(0.1 / dt):
            bench.wrench_human_grasp = np.array([pull_n, 0.0, 0.0, 0.0, 0.0, 0.0])
        cmd = controller.step(bench.inputs(with_scan=k % 2 == 0), dt)
        bench.apply(cmd.twist_base, cmd.joint_velocities_radps, dt)
        cmds.append(cmd)
    return bench, cmds


def test_the_built_in_models_satisfy_the_protocol_and_a_registered_name_is_accepted(
    constant_model: type[ConstantModel],
) -> None:
    assert obstacle_model_names() == ("thesis", "field", "constant")
    context = Controller(_params()).obstacles
    assert isinstance(context, ConstantModel)
    for name in ("thesis", "field"):
        c = Controller(dataclasses.replace(_params(), obstacle=ObstacleParams(model=name)))
        model: ObstacleModel = c.obstacles
        assert type(model).__name__ in ("ThesisObstacleModel", "FieldModel")
        c.close()
    with pytest.raises(ParameterError, match=r"obstacle\.model"):
        register_obstacle_model("field", ConstantModel)  # a built-in name is not taken over


def test_an_unknown_model_name_is_rejected_naming_every_registered_model(
    constant_model: type[ConstantModel],
) -> None:
    with pytest.raises(ParameterError, match=r"model.*'thesis', 'field', 'constant'"):
        ObstacleParams(model="potential")
    with pytest.raises(ParameterError, match=r"obstacle\.model"):
        make_obstacle_model("potential", None)  # type: ignore[arg-type]


def test_a_third_model_s_push_enters_the_admittance_and_the_base_settles_at_the_net_force_over_damping(
    constant_model: type[ConstantModel],
) -> None:
    # Steady state of (6.3)/(6.4) with F_obs: D_base v = F_ext + F_obs, F_ext the pull less the
    # continuous deadband.
    controller = Controller(_params())
    _, cmds = _pull(controller, 4.0, 11.0)
    p = controller.params
    expected = (11.0 - p.wrench.deadband_force_n - PUSH_N) / p.admittance.damping_base[0]
    assert cmds[-1].status.code == StatusCode.OK
    assert cmds[-1].signals.wrench_obs == pytest.approx([-PUSH_N, 0.0, 0.0])
    assert cmds[-1].twist_base[0] == pytest.approx(expected, rel=1e-3)
    assert ConstantModel.last.scans_seen == len(cmds) // 2  # every other cycle brings a scan
    controller.reset()
    assert ConstantModel.last.resets == 1


def test_a_third_model_s_speed_cap_bounds_the_base_speed(
    constant_model: type[ConstantModel],
) -> None:
    constant_model.speed_cap = 0.03
    controller = Controller(_params())
    _, cmds = _pull(controller, 3.0, 30.0)
    speeds = np.array([np.hypot(*c.twist_base[:2]) for c in cmds])
    assert speeds.max() <= 0.03 + 1e-12
    assert speeds[-1] == pytest.approx(0.03, rel=1e-6)


def test_the_safety_filter_stops_the_base_before_a_third_model_s_remembered_wall(
    constant_model: type[ConstantModel],
) -> None:
    # No scan sees the wall (the bench has no boxes): only the model's points_odom can stop it.
    constant_model.wall_x_odom = 1.2
    controller = Controller(_params(safety=True))
    bench, cmds = _pull(controller, 8.0, 30.0)
    front_m = bench.pose_odom[0] + max(x for x, _ in controller.params.costmap.footprint_m)
    assert abs(cmds[-1].twist_base[0]) < 1e-3
    assert 1.2 - 0.15 < front_m < 1.2  # stopped at about d_stop (0.05 m) short of the wall
