"""The ROS benchmark (issue 16): the node's loop counters cover the measured window, not its start-up.

Timing figures are printed by ``loadshare bench`` and never asserted; this checks what the counters
mean: a timer loop cannot run more cycles than its rate allows in the window, and the node had run
for seconds (its start-up, the driver connecting, the warm-up) before the window opened.
"""

from __future__ import annotations

import pytest

pytest.importorskip("rospy")

from loadshare.ros.bench import ros_latency


def test_the_node_counters_cover_the_measured_window_and_the_total_keeps_the_start_up() -> None:
    duration_s, rate_hz = 1.5, 500.0
    out = ros_latency(duration_s, rates_hz=(rate_hz,))
    cycles = out["ros_node_cycles_500"]
    overruns, total = out["ros_node_overruns_500"], out["ros_node_overruns_total_500"]
    # at most one period's catch-up burst beyond the rate (the loop realigns when it falls behind)
    assert 0 < cycles <= rate_hz * (duration_s + 0.2) + 2
    assert 0 <= overruns <= cycles
    assert total >= overruns  # since the node started: the window's and the start-up's
    assert out["ros_latency_ms_p50"] > 0 and out["ros_latency_ms_p99"] >= out["ros_latency_ms_p50"]
    # the control thread's CPU time within a cycle is part of the cycle's wall time (the two
    # clocks are read a few microseconds apart: 0.05 ms of slack)
    cpu, wall = out["ros_node_step_cpu_ms_p50_500"], out["ros_node_step_ms_p50_500"]
    assert 0 < cpu <= wall + 0.05
    # the same counters of the node with obstacle.scan_ingest: worker, and its latency
    w_cycles = out["ros_node_cycles_500_worker"]
    assert 0 < w_cycles <= rate_hz * (duration_s + 0.2) + 2
    assert 0 <= out["ros_node_overruns_500_worker"] <= w_cycles
    assert out["ros_latency_worker_ms_p99"] >= out["ros_latency_worker_ms_p50"] > 0
