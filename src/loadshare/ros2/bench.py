"""ROS 2 benchmark: WrenchStamped → cmd_vel latency on loopback (Fast DDS), beside ROS 1's.

:func:`ros2_latency` runs from loadshare's main environment (no rclpy here): it starts, with the
``.venv-ros2`` interpreter, a controller node on the wall clock with ``trigger: wrench`` at 100 Hz
(the FT sensor clocks the loop, as in ROS 1's ``ros_latency_ms`` run), and a driver process (this
module with ``--driver``) that plays a robot standing still: FT wrench, joint states and odometry at
100 Hz and a 1081-beam scan at 33 Hz, sensor-data QoS. For every cmd_vel it records its arrival
minus the publish time of the newest wrench before it (transport + one controller cycle +
transport). Then, one after the other, a node with ``trigger: timer`` at each rate of
``rates_hz`` (500 Hz: issue 16's "10 s run of the node at 500 Hz", as ROS 1's bench), whose loop
figures and overruns within the window come from its status topic. Numbers are printed by
``loadshare bench``, never asserted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from loadshare.ros.bench_core import bench_node_yaml, log_tail
from loadshare.ros.master import start_process, stop_process
from loadshare.ros2.env import Ros2Error, default_config_path, ros2_env, ros2_python


def ros2_latency(
    duration_s: float = 4.0,
    *,
    rates_hz: tuple[float, ...] = (500.0,),
    timer_duration_s: float = 10.0,
    timeout_s: float = 120.0,
) -> dict[str, Any]:
    """Measure the ROS 2 node (see the module docstring).

    Args:
        duration_s: measuring time of the wrench-triggered run [s].
        rates_hz: loop rates of the ``trigger: timer`` runs (issue 16's 500 Hz by default).
        timer_duration_s: measuring time of each timer run [s] (issue 16's 10 s).
        timeout_s: wall-clock limit of each driver [s].

    Returns:
        ``ros2_latency_ms_p50``/``_p99``, ``ros2_loop_rate_hz`` (cmd_vel rate at the subscriber),
        ``ros2_node_step_ms_p50``/``_p99`` (wall time) with ``ros2_node_step_cpu_ms_p50``/``_p99``
        (the control thread's CPU time), ``ros2_n_cmd_vel`` and ``ros2_node_code`` of the
        wrench-triggered run; per timer rate R: ``ros2_loop_rate_hz_R``, ``ros2_loop_jitter_ms_R``,
        ``ros2_node_step_ms_p50_R``/``_p99_R``, ``ros2_node_step_cpu_ms_p50_R``/``_p99_R``,
        ``ros2_node_overruns_R`` and ``ros2_node_cycles_R`` (within the measuring window) and
        ``ros2_node_overruns_total_R`` (since the node started).

    Raises:
        Ros2Error: no ROS 2 environment, or a process failed.
    """
    res = _measure("wrench", 100.0, duration_s, timeout_s)
    node = res["node"]
    out: dict[str, Any] = {
        "ros2_latency_ms_p50": res["latency_ms_p50"],
        "ros2_latency_ms_p99": res["latency_ms_p99"],
        "ros2_n_cmd_vel": res["n_cmd_vel"],
        "ros2_loop_rate_hz": res["rate_hz"],
        "ros2_node_step_ms_p50": node.get("step_ms_p50"),
        "ros2_node_step_ms_p99": node.get("step_ms_p99"),
        "ros2_node_step_cpu_ms_p50": node.get("step_cpu_ms_p50"),
        "ros2_node_step_cpu_ms_p99": node.get("step_cpu_ms_p99"),
        "ros2_node_code": node.get("code", ""),
    }
    for rate in rates_hz:
        res = _measure("timer", float(rate), timer_duration_s, timeout_s)
        node, r = res["node"], f"{rate:g}"
        out[f"ros2_loop_rate_hz_{r}"] = res["rate_hz"]
        out[f"ros2_loop_jitter_ms_{r}"] = res["period_jitter_ms"]
        for key in ("step_ms_p50", "step_ms_p99", "step_cpu_ms_p50", "step_cpu_ms_p99",
                    "overruns", "cycles", "overruns_total"):
            out[f"ros2_node_{key}_{r}"] = node.get(key)
    return out


def _measure(trigger: str, rate_hz: float, duration_s: float, timeout_s: float) -> dict[str, Any]:
    """One run: the shipped node configuration at ``rate_hz`` with ``trigger``, and the driver."""
    python = ros2_python()
    with tempfile.TemporaryDirectory(prefix="loadshare-ros2-bench-") as tmp:
        run_dir = Path(tmp)
        cfg = run_dir / "node.yaml"
        cfg.write_text(bench_node_yaml(default_config_path(), trigger, rate_hz))
        env = ros2_env(run_dir / "log")
        node = start_process(
            [str(python), "-m", "loadshare.ros2.controller_node", "--config", str(cfg)],
            env,
            run_dir / "node.log",
        )
        try:
            argv = [str(python), "-m", "loadshare.ros2.bench", "--driver", "--config", str(cfg)]
            argv += ["--duration-s", str(duration_s)]
            driver = subprocess.run(
                argv, env=env, capture_output=True, text=True, timeout=timeout_s, check=False
            )
        except subprocess.TimeoutExpired:
            raise Ros2Error(
                f"ROS 2 benchmark driver ({trigger}, {rate_hz:g} Hz) timed out"
            ) from None
        finally:
            stop_process(node)
        if driver.returncode != 0:
            raise Ros2Error(
                f"ROS 2 benchmark driver failed: {driver.stderr.strip()[-500:]};"
                f" the node's log: {log_tail(run_dir / 'node.log')}"
            )
    result: dict[str, Any] = json.loads(driver.stdout.strip().splitlines()[-1])
    return result


def _driver(config_path: str, duration_s: float) -> dict[str, Any]:
    """The measuring side (its own process, an rclpy node; the loop is
    :class:`loadshare.ros.bench_core.LatencyProbe`'s, shared with ROS 1)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist

    from loadshare.ros.bench_core import LatencyProbe, node_statistics
    from loadshare.ros.config import load_node_config
    from loadshare.ros2 import qos
    from loadshare.ros2.lockstep import LockstepDriver, resolve_node_topic

    rclpy.init()
    cfg = load_node_config(config_path)
    drv = LockstepDriver(
        cfg, acknowledged=False, node_name="loadshare_bench_driver", state_publisher=False
    )
    probe = LatencyProbe()
    # the lock-step driver's own subscriptions stay; these measure
    drv.node.create_subscription(Twist, cfg.ros.topics.cmd_vel, probe.on_cmd_vel, qos.COMMAND)
    status_topic = resolve_node_topic(cfg.ros.topics.status, "/loadshare_node")
    drv.node.create_subscription(DiagnosticArray, status_topic, probe.on_status, 10)
    try:
        drv.pubs.pop("clock")  # the node runs on the wall clock: no /clock peer to wait for
        drv.wait_for_controller(60.0)
        clock = drv.node.get_clock()
        probe.drive(drv, lambda: clock.now().nanoseconds * 1e-9, duration_s)
    finally:
        drv.close()
        rclpy.shutdown()
    res = probe.summary()
    node = node_statistics(res.pop("status"), res.pop("status_first"))
    return {**res, "node": node}


def main(argv: list[str] | None = None) -> int:
    """``python -m loadshare.ros2.bench``: the benchmark (``--driver``: one run's measuring side)."""
    p = argparse.ArgumentParser(
        prog="python -m loadshare.ros2.bench", description=__doc__.splitlines()[0]
    )
    p.add_argument("--driver", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--config", default=str(default_config_path()), help=argparse.SUPPRESS)
    p.add_argument("--duration-s", type=float, default=4.0, help="measuring time [s]")
    args = p.parse_args(argv)
    if args.driver:
        print(json.dumps(_driver(args.config, args.duration_s)))
    else:
        print(json.dumps(ros2_latency(args.duration_s), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
