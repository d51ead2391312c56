"""The one YAML file of the ROS nodes: controller parameters plus a ``ros`` section.

The file is the :mod:`loadshare.params` YAML form of :class:`~loadshare.params.ControllerParams`
(``rate_hz``, ``watchdog``, ``admittance``, ...; missing keys keep the thesis defaults) with one
more top-level key, ``ros``, holding :class:`RosParams`: topic names, the arm command type, the loop
trigger and the publishing rates. Both nodes read the same file, so the simulator bridge speaks
exactly the topics the controller listens to. Every error names the dotted key (``ros.trigger``,
``watchdog.wrench_timeout_s``).

No rospy here: the file can be checked without a ROS installation.
"""

from __future__ import annotations

import os
import re
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from loadshare.errors import ParameterError
from loadshare.kinematics import ARM_JOINT_NAMES
from loadshare.params import (
    ControllerParams,
    from_dict,
    read_yaml_file,
    require_choice,
    require_scalar,
)

ArmCommand = Literal["velocity", "position", "action", "both"]
LoopTrigger = Literal["timer", "wrench"]

# A ROS 1 graph resource name: optional '/' or '~', then '/'-separated [A-Za-z][A-Za-z0-9_]* tokens.
_NAME_RE = re.compile(r"^[~/]?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")
_FRAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_/]*$")

DEFAULT_JOINT_NAMES: tuple[str, ...] = ARM_JOINT_NAMES


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def require_topic(name: str, value: object, *, optional: bool = False) -> str:
    """Check that ``value`` is a legal ROS 1 topic name (``""`` allowed when ``optional``)."""
    if optional and value == "":
        return ""
    if not isinstance(value, str) or not _NAME_RE.match(value):
        allowed = "a ROS name such as /front/scan or ~costmap" + (
            ", or '' to disable" if optional else ""
        )
        raise ParameterError(name, value, f"must be {allowed}")
    return value


@dataclass(frozen=True)
class RosTopics:
    """Topic names (all remappable with the usual ``from:=to`` arguments too).

    Defaults are the Thing's drivers: robotiq_ft_sensor's ``rq_sensor`` node publishes the FT 300 on
    ``robotiq_ft_wrench``; the Ridgeback's front Hokuyo is ``/front/scan`` and its EKF output
    ``/odometry/filtered``; the UR10 driver runs in the ``/ur10`` namespace.
    """

    wrench: str = "/robotiq_ft_wrench"  # in: geometry_msgs/WrenchStamped, ft_sensor frame
    scan: str = "/front/scan"  # in: sensor_msgs/LaserScan, front LIDAR
    rear_scan: str = ""  # in: sensor_msgs/LaserScan, optional rear LIDAR ('' = none)
    odometry: str = "/odometry/filtered"  # in: nav_msgs/Odometry, base_link in odom
    joint_states: str = "/joint_states"  # in: sensor_msgs/JointState, the arm joints by name
    cmd_vel: str = "/ridgeback/cmd_vel"  # out: geometry_msgs/Twist, base_link
    # out: std_msgs/Float64MultiArray [rad/s] for ros_control's joint_group_vel_controller
    arm_velocity: str = "/ur10/joint_group_vel_controller/command"
    # out: trajectory_msgs/JointTrajectory, one streamed point per cycle
    arm_trajectory: str = "/ur10/scaled_pos_joint_traj_controller/command"
    # out: control_msgs/FollowJointTrajectory action namespace (goals on <namespace>/goal)
    arm_action: str = "/ur10/scaled_pos_joint_traj_controller/follow_joint_trajectory"
    costmap: str = "~costmap"  # out: nav_msgs/OccupancyGrid, 0–100
    f_obs: str = "~f_obs"  # out: geometry_msgs/WrenchStamped, obstacle force on the base
    f_ext: str = "~f_ext"  # out: geometry_msgs/WrenchStamped, F_ext at the grasp, base_link axes
    status: str = "~status"  # out: diagnostic_msgs/DiagnosticArray, every cycle
    diagnostics: str = "/diagnostics"  # out: diagnostic_msgs/DiagnosticArray, diagnostics_rate_hz
    # in: geometry_msgs/WrenchStamped, "tare with this reading" (e.g. the mean of a zeroing phase)
    tare_wrench: str = "~tare_wrench"
    # out, with use_sim_time only: std_msgs/Header per input message (frame_id = input, stamp = its
    # stamp), so that a lock-step simulator knows its messages are in before it ticks /clock
    received: str = "~received"

    def __post_init__(self) -> None:
        for f in (
            "wrench",
            "scan",
            "odometry",
            "joint_states",
            "cmd_vel",
            "arm_velocity",
            "arm_trajectory",
            "arm_action",
            "costmap",
            "f_obs",
            "f_ext",
            "status",
            "diagnostics",
            "received",
            "tare_wrench",
        ):
            _set(self, f, require_topic(f, getattr(self, f)))
        _set(self, "rear_scan", require_topic("rear_scan", self.rear_scan, optional=True))


@dataclass(frozen=True)
class RosParams:
    """The ``ros`` section: everything the ROS adapter adds to the controller parameters."""

    topics: RosTopics = field(default_factory=RosTopics)
    # the arm command: velocity (Float64MultiArray for joint_group_vel_controller, what the Thing's
    # UR10 driver takes), position (streamed JointTrajectory points), action (one
    # FollowJointTrajectory goal per cycle, as the thesis streamed positions), or both (velocity and
    # position)
    arm_command: ArmCommand = "velocity"
    # timer: step at rate_hz on the ROS clock (with use_sim_time: at the /clock tick of a period);
    # wrench: step on every wrench message (the FT sensor clocks the loop, lowest latency), with the
    # timer as a watchdog that steps when no wrench came for 1.5 periods. Ignored with use_sim_time.
    trigger: LoopTrigger = "timer"
    joint_names: tuple[str, ...] = DEFAULT_JOINT_NAMES  # arm joints in controller order
    trajectory_time_from_start_s: float = 0.01  # [s] time_from_start of the streamed point
    tare_window_s: float = 0.25  # [s] ~tare averages the readings of this window (0: next one)
    costmap_rate_hz: float = 5.0  # [Hz] OccupancyGrid publishing rate (0 = never)
    diagnostics_rate_hz: float = 1.0  # [Hz] /diagnostics rate (0 = never)
    # [Hz] ~status at most this often while its code, inputs, faults and enabled flag stay the
    # same (a change is published in its cycle); 0 = every cycle
    status_rate_hz: float = 100.0
    base_frame: str = "base_link"  # frame of cmd_vel, f_obs, f_ext (f_ext's origin: the grasp)
    odom_frame: str = "odom"  # frame of the costmap

    def __post_init__(self) -> None:
        if not isinstance(self.topics, RosTopics):
            raise ParameterError("topics", self.topics, "must be a mapping of topic names")
        _set(
            self,
            "arm_command",
            require_choice("arm_command", self.arm_command, typing.get_args(ArmCommand)),
        )
        _set(self, "trigger", require_choice("trigger", self.trigger, typing.get_args(LoopTrigger)))
        names = self.joint_names
        if (
            isinstance(names, (str, bytes))
            or not isinstance(names, (list, tuple))
            or len(names) != 6
            or not all(isinstance(n, str) and n for n in names)
            or len(set(names)) != 6
        ):
            raise ParameterError("joint_names", names, "must be 6 distinct non-empty joint names")
        _set(self, "joint_names", tuple(names))
        _set(
            self,
            "trajectory_time_from_start_s",
            require_scalar(
                "trajectory_time_from_start_s",
                self.trajectory_time_from_start_s,
                min_value=0.0,
                strict_min=True,
            ),
        )
        _set(
            self,
            "tare_window_s",
            require_scalar("tare_window_s", self.tare_window_s, min_value=0.0, max_value=10.0),
        )
        for f in ("costmap_rate_hz", "diagnostics_rate_hz", "status_rate_hz"):
            _set(self, f, require_scalar(f, getattr(self, f), min_value=0.0, max_value=1000.0))
        for f in ("base_frame", "odom_frame"):
            v = getattr(self, f)
            if not isinstance(v, str) or not _FRAME_RE.match(v):
                raise ParameterError(f, v, "must be a TF frame name such as base_link")


def sends_velocity(mode: str) -> bool:
    """Whether arm command ``mode`` publishes joint velocities."""
    return mode in ("velocity", "both")


def sends_positions(mode: str) -> bool:
    """Whether arm command ``mode`` publishes joint position targets (trajectory or action goal)."""
    return mode in ("position", "action", "both")


@dataclass(frozen=True)
class NodeConfig:
    """What the YAML file holds: the controller's parameters and the ROS section."""

    controller: ControllerParams = field(default_factory=ControllerParams)
    ros: RosParams = field(default_factory=RosParams)


def default_config_path() -> Path:
    """The shipped configuration of the Thing (``loadshare/ros/config/thing.yaml``)."""
    return Path(str(resources.files("loadshare.ros").joinpath("config", "thing.yaml")))


def config_from_dict(data: Any) -> NodeConfig:
    """Build a :class:`NodeConfig` from the parsed YAML (None = all defaults).

    Raises:
        ParameterError: naming the dotted key, the value and what is allowed.
    """
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ParameterError(
            "config", data, "must be a mapping with ControllerParams keys and 'ros'"
        )
    rest = dict(data)
    ros = from_dict(RosParams, rest.pop("ros", None), "ros")
    return NodeConfig(controller=from_dict(ControllerParams, rest), ros=ros)


def load_node_config(path: str | os.PathLike[str] | None = None) -> NodeConfig:
    """Read the node configuration (the shipped ``thing.yaml`` when ``path`` is None).

    Raises:
        ParameterError: unreadable file, invalid YAML, unknown key or bad value (naming the key).
    """
    p = default_config_path() if path is None else Path(path)
    data = read_yaml_file(p, "config file")
    return config_from_dict(data)
