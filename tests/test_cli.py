"""The command line as a user runs it: real subprocesses, JSON on stdout, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from loadshare.sim.metrics import METRIC_KEYS

EXE = [sys.executable, "-m", "loadshare.cli"]


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=timeout, check=False)


def test_run_writes_metrics_recording_and_plots_and_prints_one_json_object(tmp_path: Path) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        "description: a short frontal pull\n"
        "duration_s: 3.0\n"
        "world:\n  obstacles:\n    - {name: box, shape: box, position_m: [2.5, 0.0], size_m: [0.356, 0.356, 0.6]}\n"
        "human:\n  model: force_profile\n  frame: robot\n"
        "  segments:\n    - {kind: step, start_s: 0.5, force_n: [6.0, 0.0, 0.0]}\n"
    )
    out = tmp_path / "out"
    proc = _run("run", str(scenario), "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(proc.stdout)
    assert set(METRIC_KEYS) <= set(metrics)
    assert metrics["scenario"] == "short" and metrics["duration_s"] == pytest.approx(3.0)
    assert json.loads((out / "metrics.json").read_text())["distance_m"] == metrics["distance_m"]
    for name in ("recording.npz", "velocity.png", "costmap_closest.png", "trajectory.png"):
        assert (out / name).stat().st_size > 0
    assert metrics["distance_m"] > 0.05  # the pull moved the robot


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("run", "no_such_scenario"), "scenario = 'no_such_scenario'"),
        (("compare", "frontal", "--controllers", "thesis,bogus"), "controller = 'bogus'"),
        (("run", "frontal", "--params", "/nonexistent/params.yaml"), "params file"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_field(args: tuple[str, ...], fragment: str,
                                                          tmp_path: Path) -> None:
    proc = _run(*args, "--out", str(tmp_path / "o")) if args[0] == "run" else _run(*args)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("loadshare: error: ")
    assert fragment in lines[0]
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_bad_parameter_value_names_the_key(tmp_path: Path) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("admittance:\n  mass_base: [0.1, 0.1, 10, 10, 10, -1]\n")
    proc = _run("run", "frontal", "--params", str(params), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "admittance.mass_base" in proc.stderr


def test_scenarios_lists_every_builtin_with_a_description() -> None:
    proc = _run("scenarios", "--json")
    assert proc.returncode == 0
    scenarios = json.loads(proc.stdout)["scenarios"]
    for name in ("free_x", "free_y", "free_yaw", "frontal", "corner", "cluttered"):
        assert scenarios[name]


def test_bench_json_has_every_spec_key() -> None:
    proc = _run("bench", "--json", "--only", "control_step,costmap_update")
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    for key in ("control_step_us_p50", "control_step_us_p99", "costmap_update_ms_p50", "costmap_update_ms_p99",
                "field_update_ms_p50", "safety_filter_us_p50", "sim_realtime_factor", "ros_latency_ms_p50",
                "ros_latency_ms_p99"):
        assert key in figures
    assert figures["control_step_us_p50"] > 0 and figures["costmap_update_ms_p50"] > 0
    # issue 16: the defaults' step printed against the thesis chain measured in the same run
    ratio = figures["control_step_us_p50"] / figures["control_step_no_safety_us_p50"]
    assert figures["control_step_over_thesis_p50"] == pytest.approx(ratio, rel=1e-12)
    # and the same step after a 100 Hz loop's pause, against the back-to-back one
    paced = figures["control_step_paced_us_p50"] / figures["control_step_us_p50"]
    assert figures["control_step_paced_over_back_to_back_p50"] == pytest.approx(paced, rel=1e-12)
    spin = figures["control_step_spin_paced_us_p50"] / figures["control_step_us_p50"]
    assert figures["control_step_spin_paced_over_back_to_back_p50"] == pytest.approx(spin, rel=1e-12)
    cold = figures["control_step_cold_us_p50"] / figures["control_step_us_p50"]
    assert figures["control_step_cold_over_back_to_back_p50"] == pytest.approx(cold, rel=1e-12)
    cold_thesis = figures["control_step_cold_us_p50"] / figures["control_step_no_safety_cold_us_p50"]
    assert figures["control_step_cold_over_thesis_p50"] == pytest.approx(cold_thesis, rel=1e-12)
    # the machine's yardstick, timed the same three ways in the same run
    for mode in ("", "spin_"):
        ratio = figures[f"reference_loop_{mode}paced_us_p50"] / figures["reference_loop_us_p50"]
        assert figures[f"reference_loop_{mode}paced_over_back_to_back_p50"] == pytest.approx(ratio, rel=1e-12)
