"""Fixtures of the ROS tests: one real rosmaster on loopback for the session, stopped by its pid.

The test process itself becomes one rospy node (rospy allows one per process); it plays the drivers
with :class:`loadshare.ros.lockstep.LockstepDriver`. Nodes under test are separate processes started
with the venv's interpreter and stopped by their pid.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

rospy = pytest.importorskip("rospy")

from loadshare.ros.master import RosMaster, start_process, stop_process  # noqa: E402
from loadshare.ros.package import make_ros_package  # noqa: E402


@pytest.fixture(scope="session")
def ros_master(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RosMaster]:
    """A rosmaster on a free 127.0.0.1 port with /use_sim_time set (nodes follow /clock)."""
    run_dir = tmp_path_factory.mktemp("ros_run")
    master = RosMaster(run_dir, package_path=make_ros_package(run_dir / "ros_packages")).start()
    try:
        master.set_param("/use_sim_time", True)
        yield master
    finally:
        master.stop()


@pytest.fixture(scope="session")
def ros_node(ros_master: RosMaster) -> Iterator[None]:
    """Make this test process a rospy node of the session's master."""
    with pytest.MonkeyPatch.context() as mp:
        for k, v in ros_master.env.items():
            mp.setenv(k, v)
        rospy.init_node("loadshare_pytest", anonymous=True, disable_signals=True)
        yield
        rospy.signal_shutdown("tests finished")


@pytest.fixture
def spawn(
    ros_master: RosMaster, tmp_path: Path
) -> Iterator[Callable[..., subprocess.Popen[bytes]]]:
    """Start ``python -m MODULE ARGS...`` in the run's ROS environment; stopped by pid after."""
    procs: list[subprocess.Popen[bytes]] = []

    def _spawn(module: str, *args: str, log: str = "node") -> subprocess.Popen[bytes]:
        proc = start_process(
            [sys.executable, "-m", module, *args], ros_master.env, tmp_path / f"{log}.log"
        )
        procs.append(proc)
        return proc

    yield _spawn
    for proc in reversed(procs):
        stop_process(proc)
