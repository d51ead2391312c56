"""Closed-loop runs of the controller in the simulator: the thesis experiments and the runner."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from loadshare.errors import ParameterError
from loadshare.params import ControllerParams
from loadshare.sim.metrics import METRIC_KEYS
from loadshare.sim.runner import NON_DETERMINISTIC_KEYS, Recording, Result, run_scenario
from loadshare.sim.scenario import list_scenarios, load_scenario, parse_scenario

BUILTINS = ("free_x", "free_y", "free_yaw", "frontal", "corner", "cluttered")


@pytest.fixture(scope="module")
def full_runs() -> dict[str, Result]:
    return {name: run_scenario(name, seed=0, record_scans=False) for name in BUILTINS}


@pytest.mark.parametrize("name", sorted(list_scenarios()))
def test_every_builtin_scenario_is_deterministic_and_finite(name: str) -> None:
    sc = load_scenario(name).with_duration(2.5)
    a, b = run_scenario(sc, seed=7), run_scenario(sc, seed=7)
    assert set(a.recording.keys()) == set(b.recording.keys())
    for key in a.recording.arrays:
        x, y = a.recording[key], b.recording[key]
        if key in NON_DETERMINISTIC_KEYS:
            continue
        assert np.array_equal(x, y), key
        if x.dtype.kind == "f":
            if key in ("scan_ranges_m", "rear_scan_ranges_m"):  # REP 117: ±Inf valid, NaN never
                assert not np.isnan(x).any()
            else:
                assert np.isfinite(x).all(), key
    assert a.recording["t_s"].size == 250
    assert set(METRIC_KEYS) <= set(a.metrics)


def test_the_costmap_thread_changes_no_number_and_the_synchronous_map_gives_another_run() -> None:
    """The thesis force reads the map of the previous cycle's scans, whether the costmap update
    runs in its thread or inline (bit-identical); a synchronous map (latency 0) gives another run.
    That the lag is exactly one cycle: tests/report/test_report_with_simulator.py."""
    sc = load_scenario("frontal").with_duration(10.0)  # the box is in the window from about 8 s

    def run(**costmap: object) -> Result:
        base = ControllerParams()
        params = dataclasses.replace(base, costmap=dataclasses.replace(base.costmap, **costmap))
        return run_scenario(sc, params, seed=3, record_scans=False)

    threaded, inline, synchronous = run(), run(update_thread=False), run(map_latency_cycles=0)
    f_obs = threaded.recording["wrench_obs"]
    assert np.count_nonzero(f_obs[:, 0]) > 50  # the box pushed back
    for key in threaded.recording.arrays:
        if key not in NON_DETERMINISTIC_KEYS:
            assert np.array_equal(threaded.recording[key], inline.recording[key]), key
    assert not np.array_equal(f_obs, synchronous.recording["wrench_obs"])


def test_frontal_stops_short_of_the_box_while_the_pull_persists(
    full_runs: dict[str, Result],
) -> None:
    r = full_runs["frontal"]
    rec, m = r.recording, r.metrics
    t = rec["t_s"]
    last = t > t[-1] - 1.0 + 1e-9  # the last second: 100 control periods
    speed = np.hypot(rec["base_twist_base"][:, 0], rec["base_twist_base"][:, 1])
    assert speed[last].mean() < 0.01
    assert m["final_base_speed_mps"] == pytest.approx(speed[last].mean(), abs=1e-9)
    assert np.ptp(rec["base_pose_odom"][last, 0]) < 0.01  # it stands: under 1 cm of motion
    assert rec["human_force_odom"][last, 0].min() > 5.0  # still pulling
    assert m["final_base_clearance_m"] == pytest.approx(0.12, abs=0.04)
    assert not m["collided"] and m["contacts"] == 0
    assert m["success"]


@pytest.mark.parametrize("name", ["corner", "cluttered"])
def test_the_leader_carries_the_robot_into_the_success_region_without_contact(
    name: str, full_runs: dict[str, Result]
) -> None:
    m = full_runs[name].metrics
    assert not m["collided"] and m["contacts"] == 0
    assert m["min_clearance_m"] > 0.0
    assert m["success"]


@pytest.mark.parametrize(
    ("name", "base_axis", "ee_axis"), [("free_x", 0, 0), ("free_y", 1, 1), ("free_yaw", 2, 5)]
)
def test_free_space_pulses_make_the_ee_overshoot_and_the_base_move_smoothly(
    name: str, base_axis: int, ee_axis: int, full_runs: dict[str, Result]
) -> None:
    """Figs 7.2–7.4: the EE (its velocity relative to the base, Ẋ_ee of (6.4)) rises fast and swings
    back opposite after the pulse; the base responds with a smaller peak acceleration."""
    rec = full_runs[name].recording
    t = rec["t_s"]
    first = (t >= 1.0) & (t < 4.5)
    v_ee = rec["grasp_twist_rel_base"][:, ee_axis]
    v_base = rec["base_twist_base"][:, base_axis]
    peak = v_ee[first].max()
    assert peak > 0.03
    i_peak = np.flatnonzero(first)[np.argmax(v_ee[first])]
    after = first & (t > t[i_peak])
    assert v_ee[after].min() < -0.3 * peak  # overshoots opposite
    acc_ee = np.abs(np.diff(v_ee[first])) / np.diff(t[first])
    acc_base = np.abs(np.diff(v_base[first])) / np.diff(t[first])
    assert acc_base.max() < acc_ee.max()
    assert v_base[first].max() > 0.05  # the base does follow


def test_the_contact_detector_reports_a_collision_when_obstacle_avoidance_is_off(
    tmp_path: Path,
) -> None:
    path = tmp_path / "wall_no_avoidance.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "description": "pulled into a wall with the obstacle model switched off",
                "duration_s": 8.0,
                "world": {
                    "obstacles": [
                        {
                            "name": "wall",
                            "shape": "wall",
                            "from_m": [1.5, -2.0],
                            "to_m": [1.5, 2.0],
                            "height_m": 0.5,
                        }
                    ]
                },
                "human": {
                    "model": "force_profile",
                    "segments": [
                        {
                            "kind": "ramp",
                            "start_s": 0.2,
                            "duration_s": 0.5,
                            "force_n": [8.0, 0.0, 0.0],
                        }
                    ],
                },
                # Both the obstacle force and the hard safety layer off: nothing keeps it back.
                "controller": {"obstacle": {"enabled": False}, "safety": {"enabled": False}},
            }
        )
    )
    r = run_scenario(str(path), seed=0, record_scans=False)
    assert r.metrics["collided"] is True
    assert r.metrics["contacts"] >= 1
    assert r.metrics["min_clearance_m"] <= 0.0
    assert r.metrics["success"] is False
    assert any("base_link|wall" in p for p in r.recording["contact_pairs"])


def test_a_result_saves_and_loads_round_trip(tmp_path: Path) -> None:
    r = run_scenario(load_scenario("cluttered").with_duration(1.0), seed=1)
    paths = r.save(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["metrics.json", "recording.npz"]
    metrics = json.loads(paths["metrics"].read_text())
    assert metrics == json.loads(json.dumps(r.metrics))
    rec = Recording.load(paths["recording"])
    assert rec.meta["scenario"] == "cluttered" and len(rec.meta["obstacles"]) == 4
    for key in r.recording.arrays:
        assert np.array_equal(rec[key], r.recording[key]), key
    assert rec["scan_ranges_m"].shape == (rec["scan_t_s"].size, 1081)


def test_an_interrupted_run_saves_what_it_recorded_and_re_raises(tmp_path: Path) -> None:
    def stop(t_s: float, duration_s: float) -> None:
        if t_s >= 1.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_scenario("corner", seed=0, progress=stop, out_dir=tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["interrupted"] is True
    assert metrics["duration_s"] == pytest.approx(1.0)
    assert Recording.load(tmp_path / "recording.npz")["t_s"].size == 100


def test_a_control_period_that_is_not_a_multiple_of_the_physics_step_is_refused_before_writing(
    tmp_path: Path,
) -> None:
    with pytest.raises(ParameterError) as err:
        run_scenario("free_x", ControllerParams(rate_hz=300.0), out_dir=tmp_path / "never")
    assert err.value.field == "rate_hz"
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("sensor", "kind", "status"),
    [
        ("wrench", "dropout", "stale_input"),
        ("joints", "nan", "invalid_input"),
        ("scan", "dropout", "stale_input"),
    ],
)
def test_injected_sensor_faults_reach_the_controller_and_stop_the_robot(
    sensor: str, kind: str, status: str
) -> None:
    sc = parse_scenario(
        {
            "description": "fault",
            "duration_s": 2.0,
            "human": {
                "model": "force_profile",
                "segments": [{"kind": "step", "start_s": 0.2, "force_n": [6, 0, 0]}],
            },
            "faults": [{"sensor": sensor, "kind": kind, "start_s": 1.0, "end_s": 1.5}],
        }
    )
    rec = run_scenario(sc, seed=0, record_scans=False).recording
    t, codes = rec["t_s"], rec["status"]
    assert set(codes[t < 0.95]) == {"ok"}
    assert status in set(codes[(t > 1.0) & (t < 1.5)])
    stopped = codes == status
    # A controlled stop: the commanded speed never rises while stopped, and it is zero once the
    # stopping time at the Ridgeback's deceleration (v / 2.5 m/s², plus one period) has passed.
    speed = np.hypot(rec["base_twist_cmd"][:, 0], rec["base_twist_cmd"][:, 1])
    first = int(np.flatnonzero(stopped)[0])
    v0 = speed[first - 1]
    window = stopped & (t < t[first] + 0.4)
    assert np.all(np.diff(speed[window]) <= 1e-12)
    settled = stopped & (t >= t[first] + v0 / 2.5 + 0.02)
    assert settled.any() and np.all(speed[settled] == 0.0)
    assert codes[-1] == "ok"
