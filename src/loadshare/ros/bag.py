"""Export a loadshare recording (:class:`loadshare.sim.runner.Recording`) to a ROS 1 bag.

The bag holds what the robot's drivers and the controller node would have published during the run,
on the topics of the node configuration, stamped and timed with the scenario clock (plus
``time_offset_s``): the FT wrench the controller read, odometry (the true base state), joint states,
every LaserScan, cmd_vel and the arm velocity command, F_ext and F_obs, ``/clock``, and the status
code per cycle (``diagnostic_msgs/DiagnosticArray``). Keys a recording lacks are skipped. ``rosbag``
(Python API, ``rosbag info``) and ``rostopic echo -b`` read it.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import rosbag

from loadshare.io_types import (
    JointStateInput,
    OdometryInput,
    ScanInput,
    Status,
    StatusCode,
    WrenchInput,
)
from loadshare.ros import convert
from loadshare.ros.config import NodeConfig, load_node_config
from loadshare.ros.lockstep import resolve_node_topic
from loadshare.ros.status import status_to_msg


def _rows(rec: Any, *keys: str) -> bool:
    return all(k in rec for k in keys)


def _messages(
    rec: Any, config: NodeConfig, node: str, offset: float
) -> Iterator[tuple[str, Any, float]]:
    topics, ros = config.ros.topics, config.ros
    t = np.asarray(rec["t_s"], dtype=np.float64) + offset
    for k, tk in enumerate(t):
        yield "/clock", convert.clock_msg(tk), tk
        if _rows(rec, "wrench_ft"):
            yield (
                topics.wrench,
                convert.wrench_input_to_msg(WrenchInput(rec["wrench_ft"][k], tk), "ft_sensor"),
                tk,
            )
        if _rows(rec, "base_pose_odom", "base_twist_base"):
            odom = OdometryInput(rec["base_pose_odom"][k], rec["base_twist_base"][k], tk)
            yield (
                topics.odometry,
                convert.odometry_input_to_msg(odom, ros.odom_frame, ros.base_frame),
                tk,
            )
        if _rows(rec, "joint_positions_rad"):
            qd = (
                rec["joint_velocities_radps"][k] if "joint_velocities_radps" in rec else np.zeros(6)
            )
            joints = JointStateInput(rec["joint_positions_rad"][k], qd, tk)
            yield topics.joint_states, convert.joints_input_to_msg(joints, ros.joint_names), tk
        if _rows(rec, "base_twist_cmd"):
            yield topics.cmd_vel, convert.twist_to_msg(rec["base_twist_cmd"][k]), tk
        if _rows(rec, "joint_velocity_cmd_radps"):
            yield (
                topics.arm_velocity,
                convert.joint_velocities_to_msg(rec["joint_velocity_cmd_radps"][k]),
                tk,
            )
        if _rows(rec, "wrench_ext"):
            yield (
                resolve_node_topic(topics.f_ext, node),
                convert.wrench_to_msg(rec["wrench_ext"][k], ros.base_frame, tk),
                tk,
            )
        if _rows(rec, "wrench_obs"):
            yield (
                resolve_node_topic(topics.f_obs, node),
                convert.planar_wrench_to_msg(rec["wrench_obs"][k], ros.base_frame, tk),
                tk,
            )
        if _rows(rec, "status"):
            code = str(rec["status"][k])
            status = (
                Status(code=StatusCode(code))
                if code in {c.value for c in StatusCode}
                else Status(code=StatusCode.INVALID_INPUT, message=code)
            )
            yield resolve_node_topic(topics.status, node), status_to_msg(status, tk, {}, node), tk


def _scans(
    rec: Any, meta: dict[str, Any], config: NodeConfig, offset: float
) -> Iterator[tuple[str, Any, float]]:
    if not _rows(rec, "scan_t_s", "scan_ranges_m") or "scan" not in meta:
        return
    geo = meta["scan"]
    for ts, ranges in zip(rec["scan_t_s"], rec["scan_ranges_m"], strict=True):
        stamp = float(ts) + offset
        scan = ScanInput(
            np.asarray(ranges, dtype=np.float64),
            geo["angle_min_rad"],
            geo["angle_increment_rad"],
            geo["range_min_m"],
            geo["range_max_m"],
            stamp,
        )
        yield config.ros.topics.scan, convert.scan_input_to_msg(scan, "laser"), stamp


def export_rosbag(
    recording: Any,
    path: str | os.PathLike[str],
    config: NodeConfig | None = None,
    *,
    controller_node: str = "/loadshare_node",
    time_offset_s: float = 0.0,
) -> Path:
    """Write ``recording`` as a ROS 1 bag at ``path`` (replaced if it exists).

    Args:
        recording: a :class:`loadshare.sim.runner.Recording` (anything with ``[key]``, ``in``,
            ``meta``).
        path: the ``.bag`` file.
        config: topic names (default: the shipped thing.yaml).
        controller_node: node name the controller's private topics (``~f_ext``, ...) are put under.
        time_offset_s: added to every time (scenario time starts at 0) [s].

    Returns:
        The path written.
    """
    cfg = config if config is not None else load_node_config()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    meta = dict(getattr(recording, "meta", {}))
    with rosbag.Bag(str(tmp), "w") as bag:
        streams = [
            _messages(recording, cfg, controller_node, time_offset_s),
            _scans(recording, meta, cfg, time_offset_s),
        ]
        for stream in streams:
            for topic, msg, t in stream:
                bag.write(topic, msg, convert.time_from_s(t))
    os.replace(tmp, out)
    return out
