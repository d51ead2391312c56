"""The measuring side of the ROS benchmarks, for both ROS versions (no rospy or rclpy here).

:class:`LatencyProbe` plays a robot standing still through a lock-step driver (ROS 1's or ROS 2's,
:class:`loadshare.ros.lockstep_core.LockstepCore`, with ``acknowledged=False``: the node runs on
the wall clock): FT wrench, joint states at 100 Hz, odometry at 50 Hz and a 1081-beam scan at
33 Hz, all stamped with the transport's clock. For every cmd_vel it records the arrival minus the
publish time of the newest wrench before it (transport + one controller cycle + transport with
``trigger: wrench``; a timer adds the wait for its next tick), and it keeps the node's status
values as they were while measuring. :mod:`loadshare.ros.bench` and :mod:`loadshare.ros2.bench` add
their processes and subscriptions. Numbers are printed by ``loadshare bench``, never asserted.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from loadshare.io_types import JointStateInput, OdometryInput, ScanInput, WrenchInput
from loadshare.kinematics import RobotModel
from loadshare.params import ControllerParams
from loadshare.ros.lockstep_core import LockstepCore
from loadshare.ros.status_core import status_values
from loadshare.synthetic import SyntheticBench


def percentiles_ms(values_s: list[float]) -> tuple[float | None, float | None]:
    """p50 and p99 of ``values_s`` in milliseconds (None, None for no values)."""
    if not values_s:
        return None, None
    a = 1e3 * np.asarray(values_s)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def bench_node_yaml(shipped: Path, trigger: str, rate_hz: float,
                    scan_ingest: str | None = None) -> str:
    """The YAML of a benchmark's node: the shipped configuration ``shipped`` (the node as a user
    launches it) with the run's loop ``trigger`` and ``rate_hz``, the costmap at 1 Hz and, when
    given, ``obstacle.scan_ingest``."""
    data = yaml.safe_load(shipped.read_text())
    data["rate_hz"] = rate_hz
    data["ros"].update(trigger=trigger, costmap_rate_hz=1.0)
    if scan_ingest is not None:
        data.setdefault("obstacle", {})["scan_ingest"] = scan_ingest
    return str(yaml.safe_dump(data))


_NODE_FIGURES = (
    "rate_hz", "period_jitter_ms", "step_ms_p50", "step_ms_p99", "step_ms_max",
    "step_cpu_ms_p50", "step_cpu_ms_p99", "overruns",
)


def log_tail(path: Path, lines: int = 4) -> str:
    """The last ``lines`` lines of a node's log, joined by `` | ``, for a benchmark's error message
    (why the node did not connect: it exited, or it was still compiling its kernels)."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return "(no node log)"
    return " | ".join(text.strip().splitlines()[-lines:]) or "(empty node log)"


def node_statistics(status: dict[str, str], first: dict[str, str]) -> dict[str, Any]:
    """The node's loop figures from its last status while measuring (``status``) and its first
    (``first``): the loop statistics of its last cycles as floats, and ``overruns`` and
    ``cycles`` within the measuring window (the last minus the first; the node's counters run
    from its start, whose first cycles load the compiled kernels' caches) with ``*_total`` since
    the start, and ``code``."""
    out: dict[str, Any] = {key: float(status[key]) for key in _NODE_FIGURES if key in status}
    for key in ("overruns", "cycles"):
        if key in status and key in first:
            out[f"{key}_total"] = float(status[key])
            out[key] = float(status[key]) - float(first[key])
    out["code"] = status.get("code", "")
    return out


class LatencyProbe:
    """cmd_vel arrivals against the newest wrench's publish time, and the node's status."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._last_wrench_wall = float("nan")
        self.arrivals: list[float] = []
        self.latencies: list[float] = []
        self.node_status: dict[str, str] = {}
        self.node_status_first: dict[str, str] = {}  # the first status received while measuring
        self._measuring = threading.Event()
        self._answered = threading.Event()  # a first cmd_vel: the node's loop runs

    def on_cmd_vel(self, _msg: Any) -> None:
        """A cmd_vel arrived (subscribe this to the node's cmd_vel)."""
        now = time.perf_counter()
        self._answered.set()
        with self._lock:
            if self._measuring.is_set():
                self.arrivals.append(now)
                if np.isfinite(self._last_wrench_wall):
                    self.latencies.append(now - self._last_wrench_wall)

    def on_status(self, msg: Any) -> None:
        """The node's ``~status`` (kept while measuring: not the stale stops after the end)."""
        with self._lock:
            if self._measuring.is_set():
                values = status_values(msg)
                if not self.node_status_first:
                    self.node_status_first = dict(values)
                self.node_status.update(values)

    def drive(
        self,
        driver: LockstepCore,
        now_s: Callable[[], float],
        duration_s: float,
        warmup_s: float = 1.0,
        period_s: float = 0.01,
        ready_timeout_s: float = 60.0,
    ) -> None:
        """Play the robot standing still for ``warmup_s + duration_s``, measuring after the warm-up.

        The clock starts at the node's first cmd_vel: a node is connected before its loop runs (it
        compiles its kernels first, tens of seconds with empty numba caches), and a window opened
        at the connection measured nothing then.

        Args:
            driver: a connected lock-step driver (``acknowledged=False``).
            now_s: the transport's clock [s] (the stamps).
            ready_timeout_s: how long to wait for that first cmd_vel [s].

        Raises:
            TimeoutError: no cmd_vel within ``ready_timeout_s``.
        """
        if not self._answered.wait(ready_timeout_s):
            raise TimeoutError(f"the node published no cmd_vel within {ready_timeout_s:g} s")
        model = RobotModel()
        q0 = model.nominal_arm_configuration(
            model.equilibrium_grasp_pose_base(ControllerParams().admittance)
        )
        bench = SyntheticBench(model=model, q_arm=np.asarray(q0, dtype=float))
        wrench_ft, scan0 = bench.wrench_reading(), bench.scan()
        k = 0
        t_start = time.perf_counter()
        next_s = t_start
        while time.perf_counter() - t_start < warmup_s + duration_s:
            next_s += period_s
            time.sleep(max(0.0, next_s - time.perf_counter()))
            if time.perf_counter() - t_start >= warmup_s:
                self._measuring.set()
            stamp = now_s()
            driver.publish_joints(JointStateInput(bench.q_arm, np.zeros(6), stamp))
            if k % 2 == 0:
                driver.publish_odometry(OdometryInput(bench.pose_odom, np.zeros(3), stamp))
            if k % 3 == 0:
                driver.publish_scan(
                    ScanInput(
                        scan0.ranges_m,
                        scan0.angle_min_rad,
                        scan0.angle_increment_rad,
                        scan0.range_min_m,
                        scan0.range_max_m,
                        stamp,
                    )
                )
            msg = driver.convert.wrench_input_to_msg(WrenchInput(wrench_ft, stamp), "ft_sensor")
            with self._lock:
                self._last_wrench_wall = time.perf_counter()
            driver.send("wrench", msg)
            k += 1
        self._measuring.clear()
        time.sleep(0.1)

    def summary(self) -> dict[str, Any]:
        """``latency_ms_p50``/``_p99``, ``n_cmd_vel``, ``rate_hz``, ``period_jitter_ms``,
        ``period_max_ms`` (of the cmd_vel arrivals), ``status`` (the node's last values while measuring)
        and ``status_first`` (its first)."""
        with self._lock:
            periods = np.diff(np.asarray(self.arrivals))
            lat50, lat99 = percentiles_ms(self.latencies)
            return {
                "latency_ms_p50": lat50,
                "latency_ms_p99": lat99,
                "n_cmd_vel": len(self.arrivals),
                "rate_hz": float(1.0 / periods.mean()) if periods.size else None,
                "period_jitter_ms": float(1e3 * periods.std()) if periods.size else None,
                "period_max_ms": float(1e3 * periods.max()) if periods.size else None,
                "status": dict(self.node_status),
                "status_first": dict(self.node_status_first),
            }
