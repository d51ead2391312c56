"""The stress campaign: episode generation, contact attribution, and 20 simulated episodes (issue 5)."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from loadshare.kinematics import RobotModel
from loadshare.params import ControllerParams
from loadshare.sim.scenario import parse_scenario
from loadshare.stress import (
    HALF_EXTENTS_M,
    LASER_XY_M,
    VISIBLE_BEARING_RAD,
    StressEpisode,
    analyze_episode,
    format_stress_table,
    make_episode,
    run_stress,
)

REQUIRED_KEYS = ("episodes", "robot_caused_contacts", "any_contacts", "nan_commands",
                 "limit_violations", "min_clearance_m", "faults_raised")


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel(ControllerParams().robot)


def _start_frame(episode: StressEpisode, xy: np.ndarray) -> np.ndarray:
    x, y, yaw = episode.scenario.start_pose_odom
    c, s = math.cos(yaw), math.sin(yaw)
    return (xy - np.array([x, y])) @ np.array([[c, -s], [s, c]])


def test_episodes_are_deterministic_valid_scenarios() -> None:
    a, b = make_episode(7, 3), make_episode(7, 3)
    assert json.dumps(a.mapping, sort_keys=True) == json.dumps(b.mapping, sort_keys=True)
    assert json.dumps(make_episode(7, 4).mapping) != json.dumps(a.mapping)
    # The mapping is a complete scenario file: parsing it again gives the same scenario.
    assert parse_scenario(a.mapping, a.mapping["name"]) == a.scenario


def test_generated_worlds_start_clear_and_in_view_of_the_front_lidar() -> None:
    kinds, widths = set(), []
    for i in range(60):
        ep = make_episode(1, i)
        kinds.add(ep.world)
        for ob in ep.scenario.obstacles:
            outline = _start_frame(ep, ob.outline_m(0.0, 64))
            q = np.abs(outline) - np.asarray(HALF_EXTENTS_M)
            inside = np.all(q < 0.0, axis=1)
            assert not inside.any()  # no obstacle overlaps the footprint at the start
            assert 0.233 < ob.height_m <= 0.34 + 1e-9  # seen by the LIDAR, below the arm and board
            near = np.hypot(outline[:, 0], outline[:, 1]) < 2.5
            rel = outline - np.asarray(LASER_XY_M)
            bearing = np.abs(np.arctan2(rel[:, 1], rel[:, 0]))
            assert np.all(bearing[near] <= VISIBLE_BEARING_RAD + 1e-9)
        if ep.world == "corridor":
            ys = sorted(_start_frame(ep, np.array([ob.center_m]))[0, 1] for ob in ep.scenario.obstacles)
            if len(ys) == 2:
                widths.append(ys[1] - ys[0] - 0.1)  # between the faces of the 0.1 m thick walls
    assert kinds == {"boxes", "wall", "corridor", "cylinders", "clutter"}
    assert widths and min(widths) >= 0.85 - 1e-9 and max(widths) <= 1.6 + 1e-9


def test_humans_pull_with_at_most_300_newtons_and_faults_are_valid() -> None:
    human_kinds, fault_kinds = set(), set()
    for i in range(60):
        ep = make_episode(2, i)
        human_kinds.add(ep.human)
        for seg in ep.scenario.human.segments:  # type: ignore[union-attr]
            assert np.linalg.norm(seg.force_n) <= 300.0 + 1e-9
            assert np.linalg.norm(seg.torque_nm) <= 25.0 + 1e-9
        fault_kinds |= {f.kind for f in ep.scenario.faults}
        assert all(f.magnitude <= 0.0 for f in ep.scenario.faults if f.sensor == "scan")
    assert human_kinds == {"pull_nearest", "jerks", "push_back_side", "oscillate"}
    assert fault_kinds == {"dropout", "nan", "spike", "delay"}


# --------------------------------------------------------------------------------------------------
# attribution on synthetic recordings: a kinematic base driven into a box, or a box driven into it
# --------------------------------------------------------------------------------------------------
def _episode(obstacle: dict[str, object]) -> StressEpisode:
    mapping = {"name": "attribution", "description": "attribution check", "duration_s": 1.0,
               "world": {"obstacles": [obstacle]},
               "human": {"model": "force_profile", "segments": [{"kind": "step", "start_s": 0.0}]}}
    return StressEpisode(0, 0, "boxes", "pull_nearest", parse_scenario(mapping), mapping)


def _recording(model: RobotModel, twist_cmd: np.ndarray, steps: int, touch_at: int) -> dict[str, np.ndarray]:
    """A base moving with ``twist_cmd`` from the origin; the box touches it from step ``touch_at``."""
    dt = 0.01
    q = model.nominal_arm_configuration()
    t = np.arange(steps) * dt
    pose = np.zeros((steps, 3))
    pose[:, 0] = twist_cmd[0] * t
    T_g = model.frame_pose_base(q, "grasp")
    T_e = model.frame_pose_base(q, "board_end")
    rec: dict[str, np.ndarray] = {
        "t_s": t,
        "base_pose_odom": pose,
        "base_twist_limited": np.tile(twist_cmd, (steps, 1)),
        "base_twist_cmd": np.tile(twist_cmd, (steps, 1)),
        "base_twist_base": np.tile(twist_cmd, (steps, 1)),
        "joint_positions_rad": np.tile(q, (steps, 1)),
        "joint_velocity_cmd_radps": np.zeros((steps, 6)),
        "joint_targets_rad": np.tile(q, (steps, 1)),
        "grasp_position_odom": pose[:, :1] * [1, 0, 0] + T_g[:3, 3],
        "board_end_position_odom": pose[:, :1] * [1, 0, 0] + T_e[:3, 3],
        "clearance_base_m": np.zeros(steps),
        "clearance_board_m": np.ones(steps),
        "status": np.array(["ok"] * steps),
        "contact_pairs": np.array([""] * touch_at + ["base_link|box"] * (steps - touch_at)),
    }
    return rec


def test_contact_attribution_blames_the_robot_only_for_its_own_motion(model: RobotModel) -> None:
    params = ControllerParams()
    # The base drives at 0.5 m/s into a static box whose face is where its front gets at step 40.
    static = _episode({"shape": "box", "name": "box", "position_m": [0.48 + 0.2 + 0.1, 0.0],
                       "size_m": [0.2, 1.0, 0.5]})
    rec = _recording(model, np.array([0.5, 0.0, 0.0]), 60, 40)
    out = analyze_episode(SimpleNamespace(recording=rec, scenario=static.scenario, params=params),
                          static, model)
    assert out["any_contacts"] == 1 and out["robot_caused_contacts"] == 1
    c = out["contacts"][0]
    assert c["robot_approach_mps"] == pytest.approx(0.5, abs=1e-6)
    assert c["obstacle_closing_m"] == 0.0
    # The base stands still and a box drives into it at 0.4 m/s: not the robot's doing.
    moving = _episode({"shape": "box", "name": "box", "position_m": [0.48 + 0.1 + 0.2, 0.0],
                       "size_m": [0.2, 1.0, 0.5], "velocity_mps": [-0.4, 0.0]})
    rec = _recording(model, np.zeros(3), 60, 50)
    out = analyze_episode(SimpleNamespace(recording=rec, scenario=moving.scenario, params=params),
                          moving, model)
    assert out["any_contacts"] == 1 and out["robot_caused_contacts"] == 0
    # Nothing breaks a limit in these recordings; a jump to 2 m/s would (speed and acceleration).
    assert out["limit_violations"] == 0 and out["nan_commands"] == 0
    rec["base_twist_cmd"][30] = [2.0, 0.0, 0.0]
    rec["base_twist_cmd"][31] = [np.nan, 0.0, 0.0]
    out = analyze_episode(SimpleNamespace(recording=rec, scenario=moving.scenario, params=params),
                          moving, model)
    assert out["nan_commands"] == 1
    assert out["limit_violations"] == 2  # step 30 (speed and acceleration), 31 (back to 0 at once)


# --------------------------------------------------------------------------------------------------
# the simulator
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("pull_n", "model"), [(200.0, "thesis"), (300.0, "thesis"), (200.0, "field")])
def test_a_300_newton_pull_into_a_box_ends_without_contact(pull_n: float, model: str) -> None:
    # 200 N along the board is well inside the FT 300's range: the controller acts on it and drives
    # the base at its speed limit into the box; the thesis' bounded repulsion cannot hold that, the
    # safety layer stops it (about 0.14 m short: the simulated LIDAR's σ of 4 cm puts the nearest
    # hits closer than the box). 300 N saturates the sensor: a fault and a controlled stop. The
    # field model may steer around the box instead; with either model there is no contact.
    from loadshare.sim.runner import run_scenario

    mapping = {"name": "pull_into_box", "description": "a strong pull straight into a box",
               "duration_s": 4.0,
               "world": {"obstacles": [{"shape": "box", "name": "box", "position_m": [1.9, 0.0],
                                        "size_m": [0.356, 0.356, 0.3]}]},
               "human": {"model": "force_profile", "frame": "robot",
                         "segments": [{"kind": "step", "start_s": 0.2, "force_n": [pull_n, 0.0, 0.0]}]},
               "controller": {"obstacle": {"model": model}}}
    # The box's face is 1.24 m ahead of the base's front.
    result = run_scenario(parse_scenario(mapping, "pull_into_box"), seed=0, record_scans=False)
    assert result.metrics["contacts"] == 0 and not result.metrics["collided"]
    assert result.metrics["min_base_clearance_m"] >= 0.75 * ControllerParams().safety.d_stop_m - 0.03
    if pull_n < 250.0:
        assert result.metrics["peak_base_speed_mps"] > 0.5  # it really was driven at the box
        if model == "thesis":
            assert "stopped_for_obstacle" in set(result.recording["status"])


# --------------------------------------------------------------------------------------------------
# the campaign in the simulator
# --------------------------------------------------------------------------------------------------
def test_twenty_stress_episodes_have_no_robot_caused_contacts_nan_or_limit_violations() -> None:
    report = run_stress(20, seed=0)
    assert all(k in report for k in REQUIRED_KEYS)
    assert report["episodes"] == 20
    assert report["robot_caused_contacts"] == 0, format_stress_table(report)
    assert report["nan_commands"] == 0
    assert report["limit_violations"] == 0, format_stress_table(report)
    assert sum(report["clearance_distribution"]["episodes"]) == 20
    assert report["faults_raised"]["ft_saturated"] > 0  # the humans really were adversarial
    table = format_stress_table(report)
    assert "robot-caused contacts" in table and "\n" in table
    json.dumps(report)  # the --json form is plain data
