"""The ROS 2 benchmark (issue 16): the wrench-triggered run and the 500 Hz timer run's counters.

Timing figures are printed by ``loadshare bench`` and never asserted; this checks what they mean,
as ``tests/ros/test_ros_bench.py`` does for ROS 1: a timer loop cannot run more cycles than its
rate allows in the window, the node had run before the window opened, and a cycle's CPU time is
part of its wall time.
"""

from __future__ import annotations

from loadshare.ros2.bench import ros2_latency


def test_the_timer_run_counts_the_window_and_the_wrench_run_answers_every_wrench() -> None:
    duration_s, rate_hz = 1.5, 500.0
    out = ros2_latency(1.0, rates_hz=(rate_hz,), timer_duration_s=duration_s)
    # the wrench-triggered run: at most one cmd_vel per wrench (100 Hz) or watchdog tick, after it
    assert 0 < out["ros2_n_cmd_vel"] <= 100 * (1.0 + 0.2) + 2
    assert 0 < out["ros2_latency_ms_p50"] <= out["ros2_latency_ms_p99"]
    # the timer run: at most one period's catch-up burst beyond the rate in the window
    cycles = out["ros2_node_cycles_500"]
    overruns, total = out["ros2_node_overruns_500"], out["ros2_node_overruns_total_500"]
    assert 0 < cycles <= rate_hz * (duration_s + 0.2) + 2
    assert 0 <= overruns <= cycles
    assert total >= overruns  # since the node started: the window's and the start-up's
    # the control thread's CPU time within a cycle is part of the cycle's wall time (the two
    # clocks are read a few microseconds apart: 0.05 ms of slack)
    for suffix in ("", "_500"):
        cpu, wall = out[f"ros2_node_step_cpu_ms_p50{suffix}"], out[f"ros2_node_step_ms_p50{suffix}"]
        assert 0 < cpu <= wall + 0.05, suffix
