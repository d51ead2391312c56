"""A real local Ray cluster: ``ray start --head`` on loopback plus one worker node, each its own
process; a small ``sweep --ray`` gives the ``--jobs 1`` results; every process started is stopped.

Skipped only where the ``cluster`` extra (``ray``) is not installed; ``scripts/setup.sh`` installs it.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("ray")

import loadshare
from loadshare.campaign import without_timing

EXE = [sys.executable, "-m", "loadshare.cli"]
RAY = str(Path(sys.executable).parent / "ray")
NODE_IP = "127.0.0.2"  # loopback; Ray rewrites 127.0.0.1 to the machine's external address
PULL = """\
description: a steady 10 N pull along x in free space
duration_s: 1.5
human:
  model: force_profile
  frame: robot
  segments:
    - {kind: step, start_s: 0.1, force_n: [10.0, 0.0, 0.0]}
controller:
  admittance: {variable: {enabled: false}}  # the thesis' constant gains: v = F / D
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((NODE_IP, 0))
        return int(s.getsockname()[1])


def _group_members(pgid: int) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getpgid(int(entry.name)) == pgid:
                    pids.append(int(entry.name))
            except (ProcessLookupError, PermissionError):
                pass
    return pids


def _wait_for(log: Path, text: str, proc: subprocess.Popen[bytes], timeout_s: float = 120.0) -> None:
    t0 = time.monotonic()
    while text not in log.read_text(errors="replace"):
        assert proc.poll() is None, log.read_text(errors="replace")[-2000:]
        assert time.monotonic() - t0 < timeout_s, log.read_text(errors="replace")[-2000:]
        time.sleep(0.3)


_PGIDS: list[int] = []


@pytest.fixture
def ray_pgids(ray_cluster: tuple[str, dict[str, str]]) -> list[int]:
    """The process groups of the cluster's two nodes (each ``ray start`` is its own session)."""
    return list(_PGIDS)


@pytest.fixture(scope="module")
def ray_cluster() -> Iterator[tuple[str, dict[str, str]]]:
    src = str(Path(loadshare.__file__).resolve().parents[1])
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(32), "RAY_USAGE_STATS_ENABLED": "0",
           "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH", "")) if p)}
    temp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # short: Ray's socket paths must fit 107 bytes
    port = _free_port()
    address = f"{NODE_IP}:{port}"
    procs: list[subprocess.Popen[bytes]] = []
    try:
        head_log = temp / "head.log"
        with head_log.open("wb") as fh:
            procs.append(subprocess.Popen(
                [RAY, "start", "--head", f"--node-ip-address={NODE_IP}", f"--port={port}", "--num-cpus=1",
                 "--include-dashboard=false", f"--ray-client-server-port={_free_port()}",
                 f"--dashboard-agent-listen-port={_free_port()}", "--disable-usage-stats", f"--temp-dir={temp}",
                 "--block"], env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True))
        _wait_for(head_log, "Ray runtime started", procs[0])
        worker_log = temp / "worker.log"
        with worker_log.open("wb") as fh:
            procs.append(subprocess.Popen(
                [RAY, "start", f"--address={address}", f"--node-ip-address={NODE_IP}", "--num-cpus=1",
                 f"--dashboard-agent-listen-port={_free_port()}", "--disable-usage-stats", "--block"],
                env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True))
        _wait_for(worker_log, "Ray runtime started", procs[1])
        _PGIDS[:] = [p.pid for p in procs]
        yield address, env
    finally:
        tree = {pid: _start_time(pid) for pid in _tree([p.pid for p in procs])}  # both nodes, workers too
        for p in reversed(procs):  # `ray start --block` stops its node's processes on SIGTERM
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

        def survivors() -> list[int]:  # the same processes (pid and start time), still there
            return [pid for pid, t0 in tree.items() if t0 is not None and _start_time(pid) == t0]

        deadline = time.monotonic() + 30
        left = survivors()
        while left and time.monotonic() < deadline:
            time.sleep(0.5)
            left = survivors()
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)  # the nodes' sessions: logs, sockets, spilled objects
        assert not left, f"ray processes outlived their node: {left}"


def test_a_sweep_on_a_local_ray_cluster_equals_the_serial_sweep(ray_cluster: tuple[str, dict[str, str]],
                                                                tmp_path: Path) -> None:
    address, env = ray_cluster
    scenario = tmp_path / "pull.yaml"
    scenario.write_text(PULL)
    docs = {}
    for name, how in (("ray", ["--ray", address]), ("serial", ["--jobs", "1"])):
        proc = subprocess.run([*EXE, "sweep", str(scenario), "--set", "admittance.damping_base[0]=[20,40]",
                               "--seeds", "0-1", "--out", str(tmp_path / name), "--json", *how],
                              capture_output=True, text=True, timeout=900, env=env)
        assert proc.returncode == 0, proc.stderr[-3000:]
        docs[name] = json.loads(proc.stdout)
        assert "4/4 done, 0 running, 0 failed" in proc.stderr
    assert json.loads((tmp_path / "ray" / "campaign.json").read_text())["backend"] == f"ray:{address}"
    assert len(docs["ray"]["rows"]) == 4 and not docs["ray"]["failed_tasks"]
    assert json.dumps(without_timing(docs["ray"])) == json.dumps(without_timing(docs["serial"]))
    # and it is the physics: a stiffer base damping, a slower steady pull
    speeds = {r["admittance.damping_base[0]"]: r["final_base_speed_mps"] for r in docs["ray"]["rows"]}
    assert speeds[40] == pytest.approx(speeds[20] / 2.0, rel=0.03)


def test_a_stress_campaign_on_the_cluster_equals_the_serial_one(ray_cluster: tuple[str, dict[str, str]],
                                                                tmp_path: Path) -> None:
    address, env = ray_cluster
    reports = {}
    for name, how in (("ray", ["--ray", address]), ("serial", ["--jobs", "1"])):
        proc = subprocess.run([*EXE, "stress", "--episodes", "3", "--seed", "3", "--out", str(tmp_path / name),
                               "--json", *how], capture_output=True, text=True, timeout=900, env=env)
        assert proc.returncode == 0, proc.stderr[-3000:]
        reports[name] = json.loads(proc.stdout)
    assert reports["ray"]["failed_tasks"] == [] and reports["ray"]["episodes"] == 3
    assert json.dumps(without_timing(reports["ray"])) == json.dumps(without_timing(reports["serial"]))


def _parents() -> dict[int, int]:
    """pid → parent pid of every process."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            out[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    return out


def _start_time(pid: int) -> int | None:
    """The start time of process ``pid`` [clock ticks after boot] (None: no such process): with the
    pid it names one process, never a later one that reuses the pid."""
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _tree(pgids: list[int]) -> list[int]:
    """The processes of our nodes: their process groups and every descendant (Ray's workers run in
    process groups of their own, as children of the node's raylet)."""
    parents = _parents()
    found = {pid for g in pgids for pid in _group_members(g)}
    grew = True
    while grew:
        new = {pid for pid, ppid in parents.items() if ppid in found and pid not in found}
        found |= new
        grew = bool(new)
    return sorted(found)


def _running_task_pids(pgids: list[int]) -> list[int]:
    """Ray worker processes of our nodes running a campaign task (titled ``ray::execute_task``)."""
    found = []
    for pid in _tree(pgids):
        try:
            title = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0]
        except OSError:
            continue
        if title.startswith(b"ray::execute_task"):
            found.append(pid)
    return found


def test_a_sigkilled_ray_worker_loses_only_its_task_which_ray_retries(
    ray_cluster: tuple[str, dict[str, str]], ray_pgids: list[int], tmp_path: Path
) -> None:
    address, env = ray_cluster
    scenario = tmp_path / "pull.yaml"
    scenario.write_text(PULL)
    args = [*EXE, "sweep", str(scenario), "--set", "admittance.damping_base[0]=[20,30,40]", "--json"]
    proc = subprocess.Popen([*args, "--ray", address, "--out", str(tmp_path / "ray")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    killed: list[int] = []
    deadline = time.monotonic() + 600
    while not killed and proc.poll() is None and time.monotonic() < deadline:
        pids = _running_task_pids(ray_pgids)
        if pids:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])
        time.sleep(0.05)
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err[-3000:]
    assert killed, "no Ray worker was seen running a task"
    doc = json.loads(out)  # one JSON object: Ray's note about the killed worker went to stderr
    assert "A worker died or was killed" in err
    assert not doc["failed_tasks"] and len(doc["rows"]) == 3
    serial = subprocess.run([*args, "--jobs", "1", "--out", str(tmp_path / "serial")], capture_output=True,
                            text=True, timeout=900, env=env)
    assert serial.returncode == 0, serial.stderr[-3000:]
    assert json.dumps(without_timing(doc)) == json.dumps(without_timing(json.loads(serial.stdout)))


def test_an_address_without_a_cluster_is_a_one_line_error_at_once() -> None:
    with socket.socket() as s:  # a port nothing listens on
        s.bind((NODE_IP, 0))
        port = s.getsockname()[1]
    proc = subprocess.run([*EXE, "stress", "--episodes", "1", "--ray", f"{NODE_IP}:{port}"], capture_output=True,
                          text=True, timeout=120)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1
    assert lines[0].startswith(f"loadshare: error: --ray = '{NODE_IP}:{port}': must be a running Ray cluster")
