"""ROS benchmark: WrenchStamped → cmd_vel latency on loopback; the loop's achieved rate and jitter.

:func:`ros_latency` starts a private master and, one after the other, six ``loadshare_node``
processes on the wall clock (no /clock), each with the shipped ``thing.yaml`` (the node as a user
launches it) and its loop settings: ``trigger: wrench`` at 100 Hz (the FT sensor clocks the loop),
the same with ``obstacle.scan_ingest: after_commands`` (the option that ingests a cycle's scans
after its commands) and with ``worker`` (the same, in a background thread), ``trigger: timer`` at
100 Hz and at 500 Hz, and at 500 Hz with ``worker``. A driver process (this module run as
``python -m loadshare.ros.bench --driver``) plays a robot standing still: FT wrench at 100 Hz,
joint states and odometry at 100 Hz, a 1081-beam scan at 33 Hz, all stamped with the wall clock.
It reports, per run:

- latency: for every cmd_vel, its arrival time minus the publish time of the newest wrench before it
  (with ``trigger: wrench`` that is transport + one controller cycle + transport; with a timer it
  adds the wait for the next tick, up to a period);
- rate and jitter: from the cmd_vel inter-arrival times at the subscriber, and the node's own loop
  statistics from its status topic; its overruns (steps longer than the period) counted within the
  measuring window (10 s after a 1 s warm-up; issue 16's "10 s run at 500 Hz") and since its start.

Numbers are printed by ``loadshare bench``, never asserted. The calling process imports no rospy.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from loadshare.ros.bench_core import bench_node_yaml, log_tail
from loadshare.ros.config import default_config_path
from loadshare.ros.master import RosError, RosMaster, start_process, stop_process


def ros_latency(
    duration_s: float = 10.0,
    *,
    rates_hz: tuple[float, ...] = (100.0, 500.0),
    timeout_s: float = 120.0,
) -> dict[str, Any]:
    """Measure the ROS adapter on loopback (see the module docstring).

    Args:
        duration_s: measuring time per run [s] (after the node is connected and warmed up).
        rates_hz: loop rates of the ``trigger: timer`` runs.
        timeout_s: wall-clock limit per run [s].

    Returns:
        ``ros_latency_ms_p50``/``_p99`` (wrench-triggered loop),
        ``ros_latency_after_commands_ms_p50``/``_p99`` (the same with the scans ingested after
        the commands), ``ros_latency_worker_ms_*`` (``scan_ingest: worker``: after the commands,
        in the background thread), ``ros_latency_timer_ms_p50``/``_p99``
        (100 Hz timer), and per timer rate R: ``ros_loop_rate_hz_R``, ``ros_loop_jitter_ms_R``
        (std of the cmd_vel period at the subscriber), ``ros_loop_period_max_ms_R``,
        ``ros_node_step_ms_p50_R``/``_p99_R`` (the node's last 500 cycles, wall time) and
        ``ros_node_step_cpu_ms_p50_R``/``_p99_R`` (the control thread's CPU time over them),
        ``ros_node_overruns_R`` and
        ``ros_node_cycles_R`` (cycles longer than the period, and all cycles, within the measuring
        window), ``ros_node_overruns_total_R`` (since the node started, its start-up included);
        for each rate above 100 Hz the same with ``scan_ingest: worker``, keys ending ``_R_worker``.
    """
    runs: list[tuple[str, float, str, str | None]] = [
        ("wrench", 100.0, "trigger", None),
        ("wrench", 100.0, "trigger_after_commands", "after_commands"),
        ("wrench", 100.0, "trigger_worker", "worker"),
    ]
    runs += [("timer", float(r), f"timer_{r:g}", None) for r in rates_hz]
    runs += [("timer", float(r), f"timer_{r:g}_worker", "worker") for r in rates_hz if r > 100.0]
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="loadshare-ros-bench-") as tmp:
        run_dir = Path(tmp)
        master = RosMaster(run_dir).start()
        try:
            for trigger, rate, label, ingest in runs:
                res = _measure(
                    master, run_dir / label, trigger, rate, duration_s, timeout_s, ingest
                )
                if trigger == "wrench":
                    key = "ros_latency" if ingest is None else f"ros_latency_{ingest}"
                    out[f"{key}_ms_p50"], out[f"{key}_ms_p99"] = (
                        res["latency_ms_p50"],
                        res["latency_ms_p99"],
                    )
                    continue
                r = f"{rate:g}" if ingest is None else f"{rate:g}_{ingest}"
                if rate == 100.0 and ingest is None:
                    out["ros_latency_timer_ms_p50"] = res["latency_ms_p50"]
                    out["ros_latency_timer_ms_p99"] = res["latency_ms_p99"]
                out[f"ros_loop_rate_hz_{r}"] = res["rate_hz"]
                out[f"ros_loop_jitter_ms_{r}"] = res["period_jitter_ms"]
                out[f"ros_loop_period_max_ms_{r}"] = res["period_max_ms"]
                out[f"ros_node_step_ms_p99_{r}"] = res["node"].get("step_ms_p99")
                out[f"ros_node_step_cpu_ms_p99_{r}"] = res["node"].get("step_cpu_ms_p99")
                out[f"ros_node_step_ms_p50_{r}"] = res["node"].get("step_ms_p50")
                out[f"ros_node_step_cpu_ms_p50_{r}"] = res["node"].get("step_cpu_ms_p50")
                out[f"ros_node_overruns_{r}"] = res["node"].get("overruns")
                out[f"ros_node_cycles_{r}"] = res["node"].get("cycles")
                out[f"ros_node_overruns_total_{r}"] = res["node"].get("overruns_total")
        finally:
            master.stop()
    return out


def _measure(
    master: RosMaster,
    run_dir: Path,
    trigger: str,
    rate_hz: float,
    duration_s: float,
    timeout_s: float,
    scan_ingest: str | None = None,
) -> dict[str, Any]:
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = run_dir / "node.yaml"
    cfg.write_text(bench_node_yaml(default_config_path(), trigger, rate_hz, scan_ingest))
    node_name = f"ls_bench_{run_dir.name}"
    node = start_process(
        [
            sys.executable,
            "-m",
            "loadshare.ros.controller_node",
            "--config",
            str(cfg),
            f"__name:={node_name}",
        ],
        master.env,
        run_dir / "node.log",
    )
    try:
        driver = subprocess.run(
            [
                sys.executable,
                "-m",
                "loadshare.ros.bench",
                "--driver",
                "--node",
                f"/{node_name}",
                "--duration-s",
                str(duration_s),
            ],
            env=master.env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise RosError(f"ROS benchmark driver ({trigger}, {rate_hz:g} Hz) timed out") from None
    finally:
        stop_process(node)
    if driver.returncode != 0:
        raise RosError(
            f"ROS benchmark driver failed: {driver.stderr.strip().splitlines()[-1:]};"
            f" the node's log: {log_tail(run_dir / 'node.log')}"
        )
    result: dict[str, Any] = json.loads(driver.stdout.strip().splitlines()[-1])
    return result


# ------------------------------------------------------------------------------------------ driver
def _driver(node: str, duration_s: float) -> dict[str, Any]:
    """The measuring side (runs in its own process, a rospy node; the loop is
    :class:`loadshare.ros.bench_core.LatencyProbe`'s, shared with ROS 2)."""
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist

    from loadshare.ros.bench_core import LatencyProbe, node_statistics
    from loadshare.ros.config import load_node_config
    from loadshare.ros.lockstep import LockstepDriver, resolve_node_topic

    rospy.init_node("loadshare_bench_driver", anonymous=True, disable_signals=True)
    cfg = load_node_config()
    drv = LockstepDriver(cfg, controller_node=node, acknowledged=False)
    probe = LatencyProbe()
    subs = [
        rospy.Subscriber(
            cfg.ros.topics.cmd_vel, Twist, probe.on_cmd_vel, queue_size=1000, tcp_nodelay=True
        ),
        rospy.Subscriber(
            resolve_node_topic(cfg.ros.topics.status, node),
            DiagnosticArray,
            probe.on_status,
            queue_size=10,
            tcp_nodelay=True,
        ),
    ]
    deadline = time.monotonic() + 60.0
    while not all(p.get_num_connections() > 0 for n, p in drv.pubs.items() if n != "clock") or any(
        s.get_num_connections() == 0 for s in subs
    ):
        if time.monotonic() > deadline:
            raise RosError(f"controller {node} did not connect")
        time.sleep(0.02)
    probe.drive(drv, lambda: rospy.get_rostime().to_sec(), duration_s)
    res = probe.summary()
    node_stats = node_statistics(res.pop("status"), res.pop("status_first"))
    rospy.signal_shutdown("benchmark done")
    return {**res, "node": node_stats}


def main(argv: list[str] | None = None) -> int:
    """``python -m loadshare.ros.bench``: the benchmark (``--driver``: one run's measuring side)."""
    p = argparse.ArgumentParser(
        prog="python -m loadshare.ros.bench", description=__doc__.splitlines()[0]
    )
    p.add_argument("--driver", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--node", default="/loadshare_node", help=argparse.SUPPRESS)
    p.add_argument("--duration-s", type=float, default=4.0, help="measuring time per run [s]")
    args = p.parse_args(argv)
    if args.driver:
        print(json.dumps(_driver(args.node, args.duration_s)))
    else:
        print(json.dumps(ros_latency(args.duration_s), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
