"""``loadshare ros-demo SCENARIO``: run a scenario over ROS with a private master, headless.

Starts a rosmaster on a free 127.0.0.1 port, generates the ``loadshare`` ROS package for this
interpreter (:mod:`loadshare.ros.package`), runs ``roslaunch loadshare sim.launch`` (simulator
bridge + controller node, lock-step on /clock), optionally records a bag with ``rosbag record``,
and stops every process it started, by pid, also on error or Ctrl-C. Returns the metrics of
``loadshare run`` plus ``ros_latency_ms_p50``/``_p99``, ``ros_missed_ticks``, and where it ran
(``ros_master_uri``, ``ros_run_dir`` with the logs).
"""

from __future__ import annotations

import json as json_module
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from loadshare.ros.config import load_node_config
from loadshare.ros.lockstep import resolve_node_topic
from loadshare.ros.master import RosError, RosMaster, start_process, stop_process
from loadshare.ros.package import make_ros_package

METRICS_FILE = "metrics.json"


def _log(msg: str) -> None:
    print(f"loadshare ros-demo: {msg}", file=sys.stderr, flush=True)


def _tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def bag_topics(controller_node: str = "/loadshare_node") -> list[str]:
    """The topics a recorded sim run holds: drivers, commands, controller outputs, /clock."""
    t = load_node_config().ros.topics
    own = [resolve_node_topic(x, controller_node) for x in (t.f_ext, t.f_obs, t.status, t.costmap)]
    return [
        "/clock",
        t.wrench,
        t.scan,
        t.odometry,
        t.joint_states,
        t.cmd_vel,
        t.arm_velocity,
        t.arm_trajectory,
        *own,
    ]


def record_bag_process(
    master: RosMaster, bag_path: Path, topics: list[str], log: Path
) -> subprocess.Popen[bytes]:
    """Start ``rosbag record -O bag_path topics...`` on ``master`` (SIGINT closes the bag)."""
    exe = shutil.which("rosbag")
    argv = (
        [exe] if exe else [sys.executable, "-c", "import rosbag.rosbag_main as m; m.rosbagmain()"]
    )
    return start_process(
        [*argv, "record", "-O", str(bag_path), "--tcpnodelay", *topics], master.env, log
    )


def ros_demo(
    scenario: str,
    json: bool = False,
    *,
    out_dir: str | Path | None = None,
    seed: int = 0,
    record_bag: str | Path | None = None,
    timeout_s: float | None = None,
) -> dict[str, Any]:
    """Run ``scenario`` through ``sim.launch`` on a private master and return its metrics.

    Args:
        scenario: built-in scenario name or scenario file (a path without spaces).
        json: when False, a human-readable summary is printed to stdout at the end; progress
            always goes to stderr.
        out_dir: where ``metrics.json`` and ``recording.npz`` go (default: a temporary folder).
        seed: sensor noise seed.
        record_bag: also record the run with ``rosbag record`` into this ``.bag`` file.
        timeout_s: wall-clock limit of the whole run (default: 120 s + 20 × the scenario duration).

    Raises:
        ParameterError: bad scenario (before anything starts).
        RosError: a ROS process failed or the run did not finish in time.
    """
    from loadshare.sim.scenario import load_scenario

    sc = load_scenario(scenario)
    run_dir = Path(tempfile.mkdtemp(prefix="loadshare-ros-demo-"))
    out = Path(out_dir).resolve() if out_dir is not None else run_dir / "result"
    limit_s = timeout_s if timeout_s is not None else 120.0 + 20.0 * sc.duration_s
    master = RosMaster(run_dir, package_path=make_ros_package(run_dir / "ros_packages"))
    procs: list[subprocess.Popen[bytes]] = []
    launch_log = run_dir / "roslaunch.log"
    wall0 = time.monotonic()
    try:
        master.start()
        _log(f"master {master.uri}, logs in {run_dir}")
        master.set_param("/use_sim_time", True)  # before rosbag starts: bag times = simulated times
        if record_bag is not None:
            bag = Path(record_bag).resolve()
            bag.parent.mkdir(parents=True, exist_ok=True)
            procs.append(record_bag_process(master, bag, bag_topics(), run_dir / "rosbag.log"))
        launch_argv = [
            sys.executable,
            "-c",
            "import roslaunch; roslaunch.main()",
            "loadshare",
            "sim.launch",
            f"scenario:={sc.source or scenario}",
            f"out:={out}",
            f"seed:={seed}",
        ]
        launch = start_process(launch_argv, master.env, launch_log)
        procs.append(launch)
        _log(f"running {sc.name} ({sc.duration_s:.1f} s simulated) through sim.launch")
        try:
            launch.wait(timeout=limit_s)
        except subprocess.TimeoutExpired:
            raise RosError(
                f"sim.launch did not finish within {limit_s:.0f} s:\n{_tail(launch_log)}"
            ) from None
    finally:
        for p in reversed(procs):
            stop_process(p)
        master.stop()
    metrics_path = out / METRICS_FILE
    if not metrics_path.is_file():
        raise RosError(f"the simulator bridge wrote no {metrics_path}:\n{_tail(launch_log)}")
    metrics: dict[str, Any] = json_module.loads(metrics_path.read_text())
    metrics["ros_demo_wall_s"] = round(time.monotonic() - wall0, 3)
    metrics["ros_master_uri"] = master.uri
    metrics["ros_run_dir"] = str(run_dir)
    if not json:
        keys = (
            "scenario",
            "collided",
            "contacts",
            "min_clearance_m",
            "success",
            "duration_s",
            "distance_m",
            "peak_base_speed_mps",
            "final_base_speed_mps",
            "ros_latency_ms_p50",
            "ros_latency_ms_p99",
            "ros_missed_ticks",
            "realtime_factor",
        )
        for k in keys:
            print(f"{k:24s} {metrics.get(k)}")
    return metrics
