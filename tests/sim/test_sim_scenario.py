"""Scenario files: built-ins load, user paths work, malformed files name the offending key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from loadshare.errors import ParameterError
from loadshare.params import ControllerParams
from loadshare.sim.human import ForceProfileSpec, LeaderSpec
from loadshare.sim.model import check_control_period
from loadshare.sim.scenario import list_scenarios, load_scenario, parse_scenario

BUILTINS = ("free_x", "free_y", "free_yaw", "frontal", "corner", "cluttered")
MINIMAL = {
    "description": "d",
    "duration_s": 1.0,
    "human": {"model": "force_profile", "segments": [{"kind": "step", "start_s": 0.0}]},
}


def _with(**changes: object) -> dict[str, object]:
    d = dict(MINIMAL)
    d.update(changes)
    return d


def test_every_builtin_scenario_is_listed_with_a_one_line_description() -> None:
    listed = list_scenarios()
    assert set(BUILTINS) <= set(listed)
    for name, description in listed.items():
        assert description and "\n" not in description
        assert load_scenario(name).name == name


def test_builtin_geometry_follows_the_thesis_experiments() -> None:
    frontal = load_scenario("frontal")
    (box,) = frontal.obstacles
    assert box.half_extents_m[0] * 2 == pytest.approx(0.356) and box.half_extents_m[
        1
    ] * 2 == pytest.approx(0.356)
    assert box.height_m < 0.75  # below the board (carried about 0.8 m above the floor)
    cluttered = load_scenario("cluttered")
    assert len(cluttered.obstacles) == 4
    b3, b4 = cluttered.obstacles[2:]
    gap = abs(b3.center_m[1] - b4.center_m[1]) - b3.half_extents_m[1] - b4.half_extents_m[1]
    assert gap == pytest.approx(1.20, abs=1e-9)
    corner = load_scenario("corner")
    walls = {o.name: o for o in corner.obstacles}
    width_x = walls["inner_wall_x"].center_m[1] - walls["outer_wall_x"].center_m[1] - 0.1
    width_y = walls["outer_wall_y"].center_m[0] - walls["inner_wall_y"].center_m[0] - 0.1
    assert width_x == pytest.approx(2.0) and width_y == pytest.approx(2.0)
    assert isinstance(corner.human, LeaderSpec) and isinstance(cluttered.human, LeaderSpec)
    assert (
        isinstance(frontal.human, LeaderSpec) and frontal.human.force_limit_n == 6.0
    )  # constant pull
    for name in ("free_x", "free_y", "free_yaw"):
        assert isinstance(load_scenario(name).human, ForceProfileSpec)


def test_a_user_file_path_is_accepted_where_a_builtin_name_is(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(
        yaml.safe_dump(
            _with(
                world={
                    "obstacles": [
                        {"shape": "wall", "from_m": [0, 2], "to_m": [4, 2], "thickness_m": 0.2}
                    ]
                }
            )
        )
    )
    sc = load_scenario(str(path))
    assert sc.name == "mine"
    (wall,) = sc.obstacles
    assert wall.center_m == pytest.approx((2.0, 2.0))
    assert wall.half_extents_m == pytest.approx((2.0, 0.1, 0.6))
    assert wall.yaw_rad == pytest.approx(0.0)


def test_a_wall_is_a_box_rotated_along_its_end_points() -> None:
    sc = parse_scenario(
        _with(world={"obstacles": [{"shape": "wall", "from_m": [1, 1], "to_m": [2, 2]}]})
    )
    (wall,) = sc.obstacles
    assert wall.yaw_rad == pytest.approx(math.pi / 4)
    assert 2 * wall.half_extents_m[0] == pytest.approx(math.sqrt(2))


def test_an_unknown_builtin_name_lists_the_builtins() -> None:
    with pytest.raises(ParameterError) as err:
        load_scenario("no_such_scenario")
    assert err.value.field == "scenario"
    assert "frontal" in str(err.value)


@pytest.mark.parametrize(
    ("data", "field", "hint"),
    [
        (_with(durration_s=3), "durration_s", "allowed keys"),
        ({k: v for k, v in MINIMAL.items() if k != "human"}, "human", "required"),
        (_with(duration_s=-1), "duration_s", ">"),
        (
            _with(world={"obstacles": [{"shape": "sphere", "position_m": [0, 0]}]}),
            "world.obstacles[0].shape",
            "'box', 'cylinder', 'wall'",
        ),
        (
            _with(world={"obstacles": [{"shape": "box", "position_m": [0, 0], "size_m": [1, 1]}]}),
            "world.obstacles[0].size_m",
            "3 elements",
        ),
        (
            _with(
                world={"obstacles": [{"shape": "cylinder", "position_m": [0, 0], "radius_m": 0.2}]}
            ),
            "world.obstacles[0].height_m",
            "required",
        ),
        (_with(human={"model": "robot"}), "human.model", "'force_profile', 'leader'"),
        (
            _with(human={"model": "force_profile", "segments": [{"kind": "pulse", "start_s": 1}]}),
            "human.segments[0].duration_s",
            "required",
        ),
        (
            _with(
                human={
                    "model": "force_profile",
                    "frame": "tool",
                    "segments": [{"kind": "step", "start_s": 0}],
                }
            ),
            "human.frame",
            "'robot', 'world'",
        ),
        (
            _with(human={"model": "leader", "waypoints_m": [[1, 2, 3]]}),
            "human.waypoints_m[0]",
            "2 elements",
        ),
        (
            _with(human={"model": "leader", "waypoints_m": [[1, 2]], "speed_mps": 0}),
            "human.speed_mps",
            ">",
        ),
        (
            _with(faults=[{"sensor": "gps", "kind": "nan", "start_s": 0, "end_s": 1}]),
            "faults[0].sensor",
            "'wrench', 'scan', 'rear_scan', 'odometry', 'joints'",
        ),
        (
            _with(faults=[{"sensor": "scan", "kind": "delay", "start_s": 0, "end_s": 1}]),
            "faults[0].delay_s",
            "required",
        ),
        (
            _with(faults=[{"sensor": "scan", "kind": "nan", "start_s": 2, "end_s": 1}]),
            "faults[0].end_s",
            ">",
        ),
        (_with(controller={"obstacle": {"k_obs": -1}}), "controller.obstacle.k_obs", ">="),
        (_with(controller={"obstacles": {}}), "controller.obstacles", "allowed keys"),
        (_with(sensors={"scan_rate_hz": 0}), "sensors.scan_rate_hz", ">"),
        (
            _with(success={"region": {"x_m": [2, 1], "y_m": [0, 1]}}),
            "success.region.x_m",
            "low < high",
        ),
        (_with(physics_dt_s=0.01), "physics_dt_s", "[0.001, 0.002]"),
        (_with(robot={"start_pose": [0, 0]}), "robot.start_pose", "3 elements"),
    ],
)
def test_a_malformed_scenario_is_rejected_with_the_key_named(
    data: dict[str, object], field: str, hint: str
) -> None:
    with pytest.raises(ParameterError) as err:
        parse_scenario(data)
    assert err.value.field == field
    assert hint in str(err.value)


def test_malformed_yaml_in_a_file_is_a_parameter_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("description: [unclosed\n")
    with pytest.raises(ParameterError) as err:
        load_scenario(path)
    assert "valid YAML" in str(err.value)


def test_controller_overrides_apply_on_top_of_the_given_parameters() -> None:
    sc = parse_scenario(_with(controller={"obstacle": {"enabled": False}}))
    base = ControllerParams(rate_hz=50.0)
    params = sc.controller_params(base)
    assert params.obstacle.enabled is False
    assert params.rate_hz == 50.0
    assert params.obstacle.k_obs == base.obstacle.k_obs


def test_the_control_period_must_be_an_integer_multiple_of_the_physics_step() -> None:
    assert check_control_period(0.01, 0.002) == 5
    assert check_control_period(0.01, 0.001) == 10
    with pytest.raises(ParameterError) as err:
        check_control_period(1.0 / 300.0, 0.002)
    assert err.value.field == "rate_hz"
    assert "integer multiple" in str(err.value)
