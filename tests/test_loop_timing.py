"""The control loop's timing statistics on the status topic: wall time and CPU time side by side."""

from __future__ import annotations

import numpy as np
import pytest

from loadshare.ros.loop_timing import LoopTiming, percentile_of_sorted


def test_the_step_wall_and_cpu_percentiles_and_the_overruns_follow_from_the_recorded_cycles() -> None:
    rng = np.random.default_rng(3)
    timing = LoopTiming(nominal_period_s=0.01, window=500)
    wall = rng.uniform(0.001, 0.02, 800)  # [s]; the window keeps the last 500
    cpu = wall * rng.uniform(0.1, 1.0, 800)
    for k, (w, c) in enumerate(zip(wall, cpu, strict=True)):
        timing.record(0.01 * k, float(w), float(c))
    out = timing.summary()
    assert out["cycles"] == 800 and out["overruns"] == int((wall > 0.01).sum())
    assert out["step_ms_p50"] == pytest.approx(1e3 * np.percentile(wall[-500:], 50))
    assert out["step_ms_p99"] == pytest.approx(1e3 * np.percentile(wall[-500:], 99))
    assert out["step_cpu_ms_p50"] == pytest.approx(1e3 * np.percentile(cpu[-500:], 50))
    assert out["step_cpu_ms_p99"] == pytest.approx(1e3 * np.percentile(cpu[-500:], 99))
    # CPU time never exceeds the wall time cycle by cycle, so neither does any percentile of it
    assert out["step_cpu_ms_p50"] <= out["step_ms_p50"] and out["step_cpu_ms_p99"] <= out["step_ms_p99"]
    assert out["rate_hz"] == pytest.approx(100.0)


def test_without_a_cpu_measurement_no_cpu_figure_is_reported() -> None:
    timing = LoopTiming(nominal_period_s=0.002)
    for k in range(10):
        timing.record(0.002 * k, 0.001)
    out = timing.summary()
    assert "step_ms_p50" in out and "step_cpu_ms_p50" not in out


def test_the_percentile_of_a_sorted_window_is_numpys_linear_percentile() -> None:
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 7, 100, 499, 500):
        a = np.sort(rng.uniform(0.0, 0.01, n))
        for q in (0.0, 1.0, 50.0, 99.0, 100.0, *rng.uniform(0.0, 100.0, 5)):
            assert percentile_of_sorted(a, q) == pytest.approx(np.percentile(a, q), rel=1e-12, abs=0)


def test_the_window_keeps_exactly_the_last_cycles_after_it_wraps_round() -> None:
    timing = LoopTiming(nominal_period_s=0.01, window=7)
    steps = np.arange(1, 20) * 1e-3  # increasing: the last 7 are 13..19 ms
    for k, s in enumerate(steps):
        timing.record(0.01 * k, float(s), None if k % 2 else float(s) / 2)
    out = timing.summary()
    assert out["step_ms_max"] == pytest.approx(19.0)
    assert out["step_ms_p50"] == pytest.approx(16.0)  # the median of 13..19
    assert out["step_cpu_ms_p50"] == pytest.approx(8.0)  # even k in it: (13, 15, 17, 19 ms) / 2
    assert out["overruns"] == 9 and out["cycles"] == 19  # 11..19 ms exceed 10 ms
