"""The node's one YAML file: shipped defaults, and every bad value refused with its dotted key."""

from __future__ import annotations

import pytest

from loadshare.errors import ParameterError
from loadshare.params import ControllerParams
from loadshare.ros.config import config_from_dict, load_node_config


def test_shipped_config_has_the_thing_topics_and_the_thesis_controller_defaults() -> None:
    cfg = load_node_config()
    t = cfg.ros.topics
    assert (t.wrench, t.scan, t.odometry, t.joint_states) == (
        "/robotiq_ft_wrench",
        "/front/scan",
        "/odometry/filtered",
        "/joint_states",
    )
    assert (t.cmd_vel, t.arm_velocity) == (
        "/ridgeback/cmd_vel",
        "/ur10/joint_group_vel_controller/command",
    )
    assert cfg.controller.rate_hz == 100.0
    # Keys the file leaves out keep the thesis defaults of loadshare.params.
    assert cfg.controller.admittance == ControllerParams().admittance
    assert cfg.controller.watchdog.wrench_timeout_s == pytest.approx(5 / 100.0)
    assert cfg.controller.watchdog.scan_timeout_s == pytest.approx(5 / 40.0)


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"ros": {"trigger": "sometimes"}}, "ros.trigger"),
        ({"ros": {"arm_command": "torque"}}, "ros.arm_command"),
        ({"ros": {"topics": {"scan": "front scan"}}}, "ros.topics.scan"),
        ({"ros": {"topics": {"cmd_velocity": "/x"}}}, "ros.topics.cmd_velocity"),
        ({"ros": {"joint_names": ["a", "b", "c"]}}, "ros.joint_names"),
        ({"ros": {"costmap_rate_hz": -1.0}}, "ros.costmap_rate_hz"),
        ({"ros": {"trajectory_time_from_start_s": 0.0}}, "ros.trajectory_time_from_start_s"),
        ({"watchdog": {"wrench_timeout_s": 0.0}}, "watchdog.wrench_timeout_s"),
        ({"rate_hz": "fast"}, "rate_hz"),
        ({"admittance": {"mass_ee": [1, 1, 1]}}, "admittance.mass_ee"),
        ({"rosy": {}}, "rosy"),
    ],
)
def test_invalid_values_are_rejected_with_the_dotted_key(data: dict, key: str) -> None:
    with pytest.raises(ParameterError) as info:
        config_from_dict(data)
    assert info.value.field == key
    assert str(info.value).startswith(f"{key} = ")


def test_unreadable_and_malformed_files_are_rejected_naming_the_file(tmp_path) -> None:
    with pytest.raises(ParameterError, match="config file"):
        load_node_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("ros: [unclosed\n")
    with pytest.raises(ParameterError, match="valid YAML"):
        load_node_config(bad)
