"""ROS 2 benchmark: WrenchStamped → cmd_vel latency on loopback (Fast DDS), beside ROS 1's.

:func:`ros2_latency` runs from loadshare's main environment (no rclpy here): it starts, with the
``.venv-ros2`` interpreter, a controller node on the wall clock with ``trigger: wrench`` at 100 Hz
(the FT sensor clocks the loop, as in ROS 1's ``ros_latency_ms`` run), and a driver process (this
module with ``--driver``) that plays a robot standing still: FT wrench, joint states and odometry at
100 Hz and a 1081-beam scan at 33 Hz, sensor-data QoS. For every cmd_vel it records its arrival
minus the publish time of the newest wrench before it (transport + one controller cycle +
transport). Numbers are printed by ``loadshare bench``, never asserted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from loadshare.ros.master import start_process, stop_process
from loadshare.ros2.env import Ros2Error, default_config_path, ros2_env, ros2_python


def ros2_latency(duration_s: float = 4.0, timeout_s: float = 120.0) -> dict[str, Any]:
    """Measure the ROS 2 node's wrench → cmd_vel latency (see the module docstring).

    Returns:
        ``ros2_latency_ms_p50``/``_p99``, ``ros2_loop_rate_hz`` (cmd_vel rate at the subscriber),
        ``ros2_node_step_ms_p99`` (wall time) with ``ros2_node_step_cpu_ms_p99`` (the control
        thread's CPU time) and ``ros2_n_cmd_vel``.

    Raises:
        Ros2Error: no ROS 2 environment, or a process failed.
    """
    python = ros2_python()
    with tempfile.TemporaryDirectory(prefix="loadshare-ros2-bench-") as tmp:
        run_dir = Path(tmp)
        data = yaml.safe_load(default_config_path().read_text())
        data["rate_hz"] = 100.0
        data["ros"].update(trigger="wrench", costmap_rate_hz=1.0)
        cfg = run_dir / "node.yaml"
        cfg.write_text(yaml.safe_dump(data))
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
            raise Ros2Error("ROS 2 benchmark driver timed out") from None
        finally:
            stop_process(node)
        if driver.returncode != 0:
            raise Ros2Error(f"ROS 2 benchmark driver failed: {driver.stderr.strip()[-500:]}")
    res: dict[str, Any] = json.loads(driver.stdout.strip().splitlines()[-1])
    return {f"ros2_{k}": v for k, v in res.items()}


def _driver(config_path: str, duration_s: float) -> dict[str, Any]:
    """The measuring side (its own process, an rclpy node; the loop is
    :class:`loadshare.ros.bench_core.LatencyProbe`'s, shared with ROS 1)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist

    from loadshare.ros.bench_core import LatencyProbe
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
    status = res["status"]
    return {
        "latency_ms_p50": res["latency_ms_p50"],
        "latency_ms_p99": res["latency_ms_p99"],
        "n_cmd_vel": res["n_cmd_vel"],
        "loop_rate_hz": res["rate_hz"],
        "node_step_ms_p99": float(status["step_ms_p99"]) if "step_ms_p99" in status else None,
        "node_step_cpu_ms_p99": (
            float(status["step_cpu_ms_p99"]) if "step_cpu_ms_p99" in status else None
        ),
        "node_code": status.get("code", ""),
    }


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
