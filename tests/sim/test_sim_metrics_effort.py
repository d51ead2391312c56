"""The effort metrics of issue 14, from synthetic recordings with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.sim.metrics import METRIC_KEYS, compute_metrics, hf_force_index, hf_force_rms
from loadshare.sim.scenario import load_scenario

DT = 0.01


def _recording(n: int) -> dict[str, np.ndarray]:
    return {
        "t_s": np.arange(n) * DT,
        "base_pose_odom": np.zeros((n, 3)),
        "base_twist_base": np.zeros((n, 3)),
        "wrench_obs": np.zeros((n, 3)),
        "human_force_odom": np.zeros((n, 3)),
        "board_end_velocity_odom": np.zeros((n, 3)),
        "human_body_position_odom": np.zeros((n, 2)),
        "human_intent_speed_mps": np.zeros(n),
        "tank_energy_j": np.zeros(n),
        "contact_onsets": np.zeros(n, dtype=int),
        "contact_count": np.zeros(n, dtype=int),
        "clearance_m": np.full(n, 1.0),
        "clearance_base_m": np.full(n, 1.0),
        "clearance_board_m": np.full(n, 1.0),
        "control_step_us": np.full(n, 50.0),
    }


def _tone(amplitude: float, hz: float, n: int) -> np.ndarray:
    """A cosine over whole periods of n samples, sampled half a sample off its peak: exact DFT bins,
    and equal first and last samples (so the end matching of the index takes nothing away)."""
    t = (np.arange(n) + 0.5) * DT
    return amplitude * np.cos(2 * np.pi * hz * t)


def test_the_high_frequency_index_is_the_share_of_force_power_above_two_hertz() -> None:
    slow, fast = _tone(3.0, 0.5, 2000), _tone(1.0, 5.0, 2000)  # 20 s
    assert hf_force_index((7.0 + slow)[:, None], DT) == pytest.approx(0.0, abs=1e-12)
    assert hf_force_index((7.0 + fast)[:, None], DT) == pytest.approx(1.0, abs=1e-12)
    # powers add: 9/2 below, 1/2 above -> 0.1
    assert hf_force_index((slow + fast)[:, None], DT) == pytest.approx(0.1, rel=1e-9)
    assert hf_force_index(np.full((100, 2), 4.0), DT) is None
    # Parseval: the part above 2 Hz of slow + fast is the 5 Hz tone, RMS 1/√2
    assert hf_force_rms((slow + fast)[:, None], DT) == pytest.approx(1 / np.sqrt(2), rel=1e-9)


def test_a_run_that_ends_at_another_force_than_it_began_has_no_high_frequency_from_the_seam() -> None:
    # A force that ramps by 1.25 N over 20 s under a 0.5 Hz sway: nothing above 2 Hz. Read as one
    # period of a periodic signal (the DFT's view) the record has a 1.25 N step at its seam, whose
    # power spreads over every frequency (0.044 N RMS above 2 Hz before the ends were matched).
    n = 2000
    ramp = 1.25 * np.arange(n) / (n - 1)
    force = (ramp + _tone(0.5, 0.5, n))[:, None]
    assert hf_force_rms(force, DT) == pytest.approx(0.0, abs=1e-12)
    assert hf_force_index(force, DT) == pytest.approx(0.0, abs=1e-12)
    assert hf_force_index(ramp[:, None], DT) is None  # a straight line: nothing but the trend
    # a real 5 Hz ripple on top is measured in full
    ripple = _tone(0.1, 5.0, n)[:, None]
    assert hf_force_rms(force + ripple, DT) == pytest.approx(0.1 / np.sqrt(2), rel=1e-9)


def test_walking_metrics_follow_from_a_known_walk_and_stop() -> None:
    # The partner walks +x at 1 m/s for 5 s and stops; the base follows at 1 m/s and runs on for
    # 0.3 s after the stop at 1 m/s (0.3 m), then stands. Force 4 N along x throughout the walk.
    n = 1000
    rec = _recording(n)
    walk = np.arange(n) < 500
    rec["human_intent_speed_mps"][walk] = 1.0
    rec["human_body_position_odom"][:, 0] = np.minimum(np.arange(n), 500) * DT + 2.3
    base_v = np.where(np.arange(n) < 530, 1.0, 0.0)
    rec["base_twist_base"][:, 0] = base_v
    rec["base_pose_odom"][:, 0] = np.concatenate([[0.0], np.cumsum(base_v[:-1]) * DT])
    rec["human_force_odom"][walk, 0] = 4.0
    rec["board_end_velocity_odom"][:, 0] = base_v
    rec["tank_energy_j"][:] = np.linspace(2.0, 1.5, n)
    m = compute_metrics(rec, load_scenario("pace_straight"), controller="field", wall_time_s=1.0)
    assert set(METRIC_KEYS) <= set(m)
    assert m["stop_overshoot_m"] == pytest.approx(0.3, abs=0.011)
    assert m["stop_overshoot_pull_m"] == m["stop_overshoot_m"]  # the partner walked away: a pull
    assert m["stop_overshoot_push_m"] is None
    assert m["cruise_mean_human_force_n"] == pytest.approx(4.0)
    assert m["cruise_mean_base_speed_mps"] == pytest.approx(1.0)
    assert m["human_work_j"] == pytest.approx(4.0 * 5.0, rel=1e-9)
    assert m["human_work_per_m_jpm"] == pytest.approx(20.0 / 5.3, rel=1e-3)
    assert m["tank_min_j"] == pytest.approx(1.5)
    assert m["time_to_complete_s"] is None  # the base never reaches x = 11
    assert m["max_lateral_drift_m"] == 0.0 and m["max_abs_yaw_rad"] == 0.0


def test_time_to_complete_is_when_the_base_enters_the_success_region_for_good() -> None:
    n = 500
    rec = _recording(n)
    x = np.zeros(n)
    x[100:200] = 12.0  # in, out again, then in for good from row 300
    x[300:] = 12.0
    rec["base_pose_odom"][:, 0] = x
    rec["base_pose_odom"][:, 2] = np.where(np.arange(n) > 400, 0.25, 0.0)
    rec["base_pose_odom"][:, 1] = np.where(np.arange(n) > 400, -0.12, 0.0)
    m = compute_metrics(rec, load_scenario("pace_straight"), controller="field", wall_time_s=1.0)
    assert m["time_to_complete_s"] == pytest.approx(3.0)
    assert m["max_abs_yaw_rad"] == pytest.approx(0.25)
    assert m["max_lateral_drift_m"] == pytest.approx(0.12)


def test_stop_overshoot_is_told_apart_for_pull_and_push_stops() -> None:
    # The partner walks +x away from the base (a pull) for 5 s at 1 m/s and stops; the base runs on
    # 0.3 m. After 2 s they walk 3 s back toward the base, which backs up ahead of them (a push),
    # and stop; the base runs on 0.12 m. Largest: the pull stop's; each kind has its own figure.
    n = 1200
    i = np.arange(n)
    rec = _recording(n)
    rec["human_intent_speed_mps"][:] = np.where((i < 500) | ((i >= 700) & (i < 1000)), 1.0, 0.0)
    body_x = np.where(i < 500, 2.3 + i * DT, 7.3)
    body_x = np.where(i >= 700, 7.3 - (np.minimum(i, 1000) - 700) * DT, body_x)
    rec["human_body_position_odom"][:, 0] = body_x
    base_v = np.where(i < 530, 1.0, 0.0) - np.where((i >= 700) & (i < 1012), 1.0, 0.0)
    rec["base_twist_base"][:, 0] = base_v
    rec["base_pose_odom"][:, 0] = np.concatenate([[0.0], np.cumsum(base_v[:-1]) * DT])
    m = compute_metrics(rec, load_scenario("stop_and_go"), controller="field", wall_time_s=1.0)
    assert m["stop_overshoot_pull_m"] == pytest.approx(0.30, abs=1e-9)
    assert m["stop_overshoot_push_m"] == pytest.approx(0.12, abs=1e-9)
    assert m["stop_overshoot_m"] == m["stop_overshoot_pull_m"]
    # the same run cut before the second stop: only a pull figure (what a run that never gets
    # back to a push stop reports)
    cut = {k: v[:900] for k, v in rec.items()}
    m = compute_metrics(cut, load_scenario("stop_and_go"), controller="field", wall_time_s=1.0)
    assert m["stop_overshoot_push_m"] is None
    assert m["stop_overshoot_pull_m"] == pytest.approx(0.30, abs=1e-9)
