"""A private ROS master on a free loopback port, and the environment of every process of a run.

Every process loadshare starts for ROS (master, roslaunch, nodes, rosbag) gets
``ROS_MASTER_URI=http://127.0.0.1:PORT``, ``ROS_IP=127.0.0.1`` (otherwise rospy advertises the
machine's external address) and ``ROS_HOME`` in the run's folder (logs stay there). Processes are
stopped by their pid (and the process group they lead, for roslaunch's children): SIGINT first,
as ROS expects, then SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType

from loadshare.errors import LoadshareError


class RosError(LoadshareError):
    """A ROS process could not be started or did not become ready."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ros_env(
    master_uri: str,
    ros_home: Path,
    package_path: Path | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """The environment of a ROS process of this run (a copy of ``base``, default ``os.environ``)."""
    env = dict(os.environ if base is None else base)
    env.update(
        ROS_MASTER_URI=master_uri,
        ROS_IP="127.0.0.1",
        ROS_HOME=str(ros_home),
        ROS_LOG_DIR=str(Path(ros_home) / "log"),
        PYTHONUNBUFFERED="1",
    )
    env.pop("ROS_HOSTNAME", None)  # ROS_HOSTNAME would win over ROS_IP
    if package_path is not None:
        paths = [
            str(package_path),
            *[p for p in env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p],
        ]
        if "/usr/share" not in paths:
            paths.append(
                "/usr/share"
            )  # Debian's ROS packages (rospkg's default when the variable is unset)
        env["ROS_PACKAGE_PATH"] = os.pathsep.join(paths)
    return env


def stop_process(proc: subprocess.Popen[bytes], timeout_s: float = 10.0) -> int | None:
    """Stop a process we started, by its pid: SIGINT, then SIGTERM, then SIGKILL.

    If the process leads its own process group (started with ``start_new_session=True``), the group
    gets each signal too, so children it spawned (roslaunch's nodes) cannot outlive it.

    Returns:
        The exit code (None if it could not be collected).
    """
    group = _own_group(proc)
    for sig, wait_s in (
        (signal.SIGINT, 0.6 * timeout_s),
        (signal.SIGTERM, 0.3 * timeout_s),
        (signal.SIGKILL, 2.0),
    ):
        if proc.poll() is not None and not (group and _group_alive(proc.pid)):
            break
        with contextlib.suppress(ProcessLookupError, PermissionError):
            if group:
                os.killpg(proc.pid, sig)
            elif proc.poll() is None:
                proc.send_signal(sig)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            if proc.poll() is not None and not (group and _group_alive(proc.pid)):
                break
            time.sleep(0.05)
    try:
        return proc.wait(timeout=1.0)
    except subprocess.TimeoutExpired:
        return None


def _own_group(proc: subprocess.Popen[bytes]) -> bool:
    try:
        return os.getpgid(proc.pid) == proc.pid
    except ProcessLookupError:
        return _group_alive(proc.pid)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def start_process(
    argv: Sequence[str], env: Mapping[str, str], log_path: Path
) -> subprocess.Popen[bytes]:
    """Start ``argv`` in its own process group with stdout and stderr to ``log_path``."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "ab") as log:
        return subprocess.Popen(
            list(argv),
            env=dict(env),
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )


class RosMaster:
    """A ``rosmaster --core`` on 127.0.0.1 that this process owns; a context manager.

    Args:
        run_dir: folder of the run (``ROS_HOME`` is ``run_dir/ros_home``; log ``rosmaster.log``).
        port: TCP port (a free one when omitted).
        package_path: a folder to put first on ``ROS_PACKAGE_PATH`` (:mod:`loadshare.ros.package`).
    """

    def __init__(
        self, run_dir: Path, port: int | None = None, package_path: Path | None = None
    ) -> None:
        self.run_dir = Path(run_dir)
        self.ros_home = self.run_dir / "ros_home"
        self.port = port
        self.package_path = package_path
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def uri(self) -> str:
        """``http://127.0.0.1:PORT``."""
        return f"http://127.0.0.1:{self.port}"

    @property
    def env(self) -> dict[str, str]:
        """Environment for every process of the run."""
        return ros_env(self.uri, self.ros_home, self.package_path)

    def start(self, timeout_s: float = 15.0) -> RosMaster:
        """Start the master and wait until it answers (on another port if ours was taken)."""
        exe = shutil.which("rosmaster")
        argv0 = (
            [exe]
            if exe
            else [
                sys.executable,
                "-c",
                "import rosmaster, sys; sys.exit(rosmaster.rosmaster_main())",
            ]
        )
        self.ros_home.mkdir(parents=True, exist_ok=True)
        fixed = self.port is not None
        for _attempt in range(1 if fixed else 3):
            if not fixed:
                self.port = free_port()
            self.proc = start_process(
                [*argv0, "--core", "-p", str(self.port), "-w", "4"],
                self.env,
                self.run_dir / "rosmaster.log",
            )
            if self._wait_ready(timeout_s):
                return self
            stop_process(self.proc)
        raise RosError(
            f"rosmaster on port {self.port} did not start: see {self.run_dir / 'rosmaster.log'}"
        )

    def _wait_ready(self, timeout_s: float) -> bool:
        assert self.proc is not None
        proxy = xmlrpc.client.ServerProxy(self.uri)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return False
            try:
                reply = proxy.getPid("/loadshare")
                if isinstance(reply, list) and reply and reply[0] == 1:
                    return True
            except OSError:
                pass
            time.sleep(0.05)
        return False

    def set_param(self, name: str, value: bool | int | float | str) -> None:
        """Set a parameter on the master (e.g. ``/use_sim_time`` before any node starts)."""
        reply = xmlrpc.client.ServerProxy(self.uri).setParam("/loadshare", name, value)
        if not (isinstance(reply, list) and reply and reply[0] == 1):
            raise RosError(f"setting {name} on {self.uri} failed: {reply!r}")

    def stop(self) -> None:
        """Stop the master (by its pid)."""
        if self.proc is not None:
            stop_process(self.proc)
            self.proc = None

    def __enter__(self) -> RosMaster:
        return self.start() if self.proc is None else self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


@contextlib.contextmanager
def running(procs: list[subprocess.Popen[bytes]]) -> Iterator[list[subprocess.Popen[bytes]]]:
    """Stop every process in ``procs`` (newest first) on exit, also on error or Ctrl-C."""
    try:
        yield procs
    finally:
        for p in reversed(procs):
            stop_process(p)
