"""Headless Chromium over the DevTools protocol, for checking HTML reports in a real browser.

Starts Debian's ``/usr/bin/chromium`` with a fresh profile and ``--remote-debugging-port=0``, reads
the port from the profile's ``DevToolsActivePort`` file, and drives one page target through a
websocket (``websockets``, already a dependency of ``mujoco``): navigate, wait for the load event,
evaluate JavaScript, collect console messages and exceptions, capture a screenshot. Nothing is
downloaded; tests that need it are skipped where Chromium is missing.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--mute-audio",
)


@dataclass
class PageCheck:
    """What the browser saw when loading one page."""

    images: list[dict[str, Any]]  # per <img>: src prefix, complete, naturalWidth, naturalHeight
    console: list[dict[str, Any]] = field(
        default_factory=list
    )  # console calls, log entries, exceptions
    screenshot_png: bytes = b""
    title: str = ""
    videos: list[dict[str, Any]] = field(
        default_factory=list
    )  # per <video>: readyState, size, error

    @property
    def errors(self) -> list[dict[str, Any]]:
        """Console errors, log errors and uncaught exceptions."""
        return [m for m in self.console if m["level"] in ("error", "exception")]


class Browser:
    """One headless Chromium process and a DevTools connection to its first page."""

    def __init__(self, width: int = 1200, height: int = 900, timeout_s: float = 30.0) -> None:
        from websockets.sync.client import connect

        self.timeout_s = timeout_s
        self.profile = Path(tempfile.mkdtemp(prefix="loadshare-chromium-"))
        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                *CHROMIUM_FLAGS,
                f"--user-data-dir={self.profile}",
                f"--window-size={width},{height}",
                "--remote-debugging-port=0",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port_file = self.profile / "DevToolsActivePort"
        deadline = time.monotonic() + timeout_s
        while not (port_file.exists() and len(port_file.read_text().split()) >= 2):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.05)
        port = port_file.read_text().split()[0]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=timeout_s) as r:
            targets = json.load(r)
        page = next(t for t in targets if t["type"] == "page")
        # entered by hand (not in a with block): the connection lives as long as the browser
        self._ws_cm = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=timeout_s)
        self.ws = self._ws_cm.__enter__()
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one DevTools command and return its result; events arriving meanwhile are kept."""
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=self.timeout_s))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return dict(msg.get("result", {}))
            self.events.append(msg)

    def wait_event(self, method: str) -> dict[str, Any]:
        """Block until the event ``method`` arrives (or was already received)."""
        for e in self.events:
            if e.get("method") == method:
                return e
        while True:
            msg = json.loads(self.ws.recv(timeout=self.timeout_s))
            self.events.append(msg)
            if msg.get("method") == method:
                return msg

    def check(self, html: Path) -> PageCheck:
        """Load ``html`` from disk, wait for load and image decoding, and report what happened."""
        self.events.clear()
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable")
        self.call("Page.navigate", url=html.resolve().as_uri())
        self.wait_event("Page.loadEventFired")
        # decode() settles once each image is decoded (or rejects for a broken one)
        self.call(
            "Runtime.evaluate",
            awaitPromise=True,
            expression=("Promise.allSettled(Array.from(document.images).map(i => i.decode()))"),
        )
        images = self.call(
            "Runtime.evaluate",
            returnByValue=True,
            expression=(
                "Array.from(document.images).map(i => ({src: i.src.slice(0, 30),"
                " complete: i.complete,"
                " naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight}))"
            ),
        )["result"]["value"]
        # metadata of every <video> loaded (or failed): then its size and error are known
        self.call(
            "Runtime.evaluate",
            awaitPromise=True,
            expression=(
                "Promise.all(Array.from(document.querySelectorAll('video')).map(v =>"
                " v.readyState >= 1 ? 1"
                " : new Promise(r => { v.onloadedmetadata = r; v.onerror = r; })))"
            ),
        )
        videos = self.call(
            "Runtime.evaluate",
            returnByValue=True,
            expression=(
                "Array.from(document.querySelectorAll('video')).map(v =>"
                " ({readyState: v.readyState,"
                " videoWidth: v.videoWidth, videoHeight: v.videoHeight, duration: v.duration,"
                " error: v.error ? v.error.code : null}))"
            ),
        )["result"]["value"]
        title = self.call("Runtime.evaluate", returnByValue=True, expression="document.title")[
            "result"
        ]["value"]
        shot = self.call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        console = []
        for e in self.events:
            method, params = e.get("method"), e.get("params", {})
            if method == "Runtime.consoleAPICalled":
                text = " ".join(
                    str(a.get("value", a.get("description", ""))) for a in params.get("args", [])
                )
                console.append(
                    {
                        "level": "error"
                        if params["type"] in ("error", "assert")
                        else params["type"],
                        "text": text,
                    }
                )
            elif method == "Log.entryAdded":
                console.append({"level": params["entry"]["level"], "text": params["entry"]["text"]})
            elif method == "Runtime.exceptionThrown":
                console.append(
                    {"level": "exception", "text": params["exceptionDetails"].get("text", "")}
                )
        return PageCheck(
            images=images,
            console=console,
            screenshot_png=base64.b64decode(shot["data"]),
            videos=videos,
            title=title,
        )

    def close(self) -> None:
        """Stop the browser (this process only) and delete its profile."""
        if getattr(self, "ws", None) is not None:
            self._ws_cm.__exit__(None, None, None)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    """A headless Chromium shared by the tests of one module."""
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail("Debian's chromium is not installed (scripts/setup.sh installs it)")
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    b = Browser()
    try:
        yield b
    finally:
        b.close()


# --------------------------------------------------------------------------------------------------
# a synthetic recording with the simulator's keys (loadshare.sim.runner), built from closed forms
# --------------------------------------------------------------------------------------------------
BOX_CENTER_M = (3.0, 0.0)
BOX_HALF_M = (0.178, 0.178, 0.3)
FOOTPRINT_FRONT_M = 0.48
LASER_XY_BASE_M = (0.393, 0.0)


def box_ranges(
    origin_xy: np.ndarray,
    yaw: float,
    angles: np.ndarray,
    center: tuple[float, float],
    half: tuple[float, ...],
    r_max: float,
) -> np.ndarray:
    """Exact ranges from ``origin_xy`` along ``yaw + angles`` to an axis-aligned box (slabs)."""
    d = np.stack([np.cos(yaw + angles), np.sin(yaw + angles)], axis=1)
    lo = np.asarray(center) - np.asarray(half[:2]) - origin_xy
    hi = np.asarray(center) + np.asarray(half[:2]) - origin_xy
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = lo / d, hi / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_far >= t_near) & (t_near > 0) & (t_near <= r_max)
    return np.where(hit, t_near, np.inf)


def make_frontal_run(
    duration_s: float = 4.0,
    dt_s: float = 0.01,
    stop_gap_m: float = 0.12,
    scan_rate_hz: float = 40.0,
    beams: int = 1081,
) -> Any:
    """A run that approaches the box like the thesis' frontal test and stops ``stop_gap_m`` short.

    Base speed v(t) = v0·(1 − t/T)² along x (T = duration), so x(T) = v0·T/3 is chosen to end
    ``stop_gap_m`` before the box face; F_ext is a constant 6 N pull, F_obs grows as the gap closes.
    """
    from loadshare.kinematics import RobotModel
    from loadshare.params import ControllerParams, to_dict
    from loadshare.report.rundata import RunData

    params = ControllerParams()
    t = np.arange(round(duration_s / dt_s)) * dt_s
    face = BOX_CENTER_M[0] - BOX_HALF_M[0]
    x_end = face - FOOTPRINT_FRONT_M - stop_gap_m
    v0 = 3.0 * x_end / duration_s
    v = v0 * (1.0 - t / duration_s) ** 2
    x = v0 * duration_s / 3.0 * (1.0 - (1.0 - t / duration_s) ** 3)
    n = t.size
    pose = np.column_stack([x, np.zeros(n), np.zeros(n)])
    rm = RobotModel(params.robot)
    q_arm = rm.nominal_arm_configuration(rm.equilibrium_grasp_pose_base(params.admittance))
    grasp_base = rm.frame_pose_base(q_arm, "grasp")[:3, 3]
    grasp = np.column_stack(
        [x + grasp_base[0], np.full(n, grasp_base[1]), np.full(n, grasp_base[2])]
    )
    end = grasp + np.array([params.robot.board_length_m, 0.0, 0.0])
    twist = np.column_stack([v, np.zeros(n), np.zeros(n)])
    grasp_twist = np.zeros((n, 6))
    grasp_twist[:, 0] = v
    gap = face - (x + FOOTPRINT_FRONT_M)
    f_obs = np.zeros((n, 3))
    f_obs[:, 0] = -6.0 * np.clip(1.0 - (gap - stop_gap_m) / 0.8, 0.0, 1.0)
    f_ext = np.zeros((n, 6))
    f_ext[:, 0] = 6.0
    body = np.column_stack([end[:, 0] + 0.3, np.full(n, 0.45)])
    arrays: dict[str, np.ndarray] = {
        "t_s": t,
        "base_pose_odom": pose,
        "base_twist_base": twist,
        "base_twist_cmd": twist.copy(),
        "base_twist_limited": twist.copy(),
        "joint_positions_rad": np.tile(q_arm, (n, 1)),
        "joint_velocities_radps": np.zeros((n, 6)),
        "joint_targets_rad": np.tile(q_arm, (n, 1)),
        "joint_velocity_cmd_radps": np.zeros((n, 6)),
        "grasp_position_odom": grasp,
        "grasp_twist_base": grasp_twist,
        "grasp_twist_rel_base": np.zeros((n, 6)),
        "board_end_position_odom": end,
        "board_end_velocity_odom": np.column_stack([v, np.zeros((n, 2))]),
        "wrench_ft": f_ext.copy(),
        "wrench_ext": f_ext,
        "wrench_obs": f_obs,
        "twist_base_virtual": twist.copy(),
        "twist_ee_virtual": np.zeros((n, 6)),
        "x_error": np.zeros((n, 6)),
        "safety_scale": np.ones(n),
        "human_force_odom": np.column_stack([np.full(n, 6.0), np.zeros((n, 2))]),
        "human_total_force_odom": np.column_stack([np.full(n, 6.0), np.zeros(n), np.full(n, 9.81)]),
        "human_torque_odom": np.zeros((n, 3)),
        "human_hand_position_odom": end.copy(),
        "human_body_position_odom": body,
        "clearance_m": gap,
        "clearance_base_m": gap,
        "clearance_board_m": np.full(n, 10.0),
        "obstacle_positions_odom": np.tile(
            [[BOX_CENTER_M[0], BOX_CENTER_M[1], BOX_HALF_M[2]]], (n, 1, 1)
        ),
        "control_step_us": np.full(n, 50.0),
        "contact_count": np.zeros(n, dtype=np.int64),
        "contact_onsets": np.zeros(n, dtype=np.int64),
        "status": np.array(["ok"] * n),
        "status_detail": np.array(["ok"] * n),
        "contact_pairs": np.array([""] * n),
    }
    fov = 1.5 * np.pi
    angles = -0.5 * fov + np.arange(beams) * fov / (beams - 1)
    scan_rows = np.arange(0, n, max(1, round(1.0 / (scan_rate_hz * dt_s))))
    ranges = [
        box_ranges(
            pose[k, :2] + np.asarray(LASER_XY_BASE_M), 0.0, angles, BOX_CENTER_M, BOX_HALF_M, 10.0
        )
        for k in scan_rows
    ]
    arrays["scan_t_s"] = t[scan_rows]
    arrays["scan_ranges_m"] = np.array(ranges, dtype=np.float32)
    arrays["scan_pose_odom"] = pose[scan_rows]
    meta = {
        "scenario": "synthetic_frontal",
        "description": "closed-form approach to a box",
        "seed": 0,
        "duration_s": duration_s,
        "physics_dt_s": 0.002,
        "control_dt_s": dt_s,
        "controller": "thesis",
        "params": to_dict(params),
        "obstacles": [
            {
                "name": "box",
                "shape": "box",
                "center_m": list(BOX_CENTER_M),
                "yaw_rad": 0.0,
                "half_extents_m": list(BOX_HALF_M),
                "velocity_mps": [0.0, 0.0],
            }
        ],
        "success_region": {"x_m": [1.5, 2.5], "y_m": [-0.3, 0.3]},
        "passage_region": None,
        "human": {"model": "force_profile", "weight_share": 0.5, "frame": "robot"},
        "footprint_m": [list(p) for p in params.costmap.footprint_m],
        "scan": {
            "angle_min_rad": float(angles[0]),
            "angle_increment_rad": float(angles[1] - angles[0]),
            "range_min_m": 0.06,
            "range_max_m": 10.0,
            "beams": beams,
            "laser_xy_base_m": list(LASER_XY_BASE_M),
        },
        "start_pose_odom": [0.0, 0.0, 0.0],
    }
    metrics = {
        "scenario": "synthetic_frontal",
        "controller": "thesis",
        "collided": False,
        "contacts": 0,
        "min_clearance_m": float(gap.min()),
        "success": True,
        "duration_s": duration_s,
        "distance_m": float(x[-1]),
        "peak_base_speed_mps": float(v.max()),
    }
    return RunData(arrays, meta, metrics)


def save_run(run: Any, folder: Path) -> Path:
    """Write ``run`` as the simulator writes a run folder (recording.npz, metrics.json)."""
    folder.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        folder / "recording.npz", meta_json=np.array(json.dumps(run.meta)), **run.arrays
    )
    (folder / "metrics.json").write_text(json.dumps(run.metrics))
    return folder


@pytest.fixture(scope="session")
def frontal_run() -> Any:
    """The synthetic frontal approach (4 s at 100 Hz, 40 Hz scans)."""
    return make_frontal_run()


@pytest.fixture()
def frontal_dir(tmp_path: Path, frontal_run: Any) -> Path:
    """The synthetic frontal approach saved as a run folder."""
    return save_run(frontal_run, tmp_path / "frontal")
