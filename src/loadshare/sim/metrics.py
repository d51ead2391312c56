"""Run metrics (docs/spec.md §9) computed from a recording.

Definitions (all from the true simulated state unless named otherwise):

- ``collided``/``contacts``: any robot–obstacle contact / number of contact onsets (a robot geom and
  an obstacle geom starting to touch), counted at every physics step.
- ``base_contacts``/``board_contacts``/``arm_contacts``: contact onsets of (robot body, obstacle)
  pairs by the part of the robot (:func:`contact_part`: the chassis, the board, the rest — UR10
  links, F/T sensor, gripper), from ``contact_pairs``.
- ``min_clearance_m``: smallest distance from the base chassis or the board to any obstacle over the
  run (MuJoCo ``mj_geomDistance``; negative when they overlap; 10 m when nothing is nearer).
  ``min_base_clearance_m``, ``min_board_clearance_m`` and ``final_base_clearance_m`` split it up.
- ``success``: no contact and, if the scenario has a success region, the base centre inside it at
  the end of the run.
- ``distance_m``: path length of the base centre; ``peak_base_speed_mps``: largest planar base
  speed; ``final_base_speed_mps``: mean planar base speed over the last second.
- Human force: the human's *effort* (hand force beyond carrying their share of the board's weight).
  ``mean_human_force_n``/``peak_human_force_n`` of its magnitude, ``human_work_j`` = ∫ F · v dt with
  v the velocity of ``board_end`` (work the human does on the board; negative when braking).
- Obstacle force: ``obstacle_work_j`` = ∫ F_obs · v dt with F_obs = (fx, fy, τz) the controller's
  obstacle wrench on the base and v = (vx, vy, ωz) the true base twist, both in ``base_link``;
  ``obstacle_braking_work_j`` = −∫ min(F_obs · v, 0) dt ≥ 0, the work by which the obstacle force
  opposed the motion, i.e. what the partner had to add because of it (0 without an obstacle force).
- ``lateral_oscillation_rms_mps``: RMS of the base velocity along ``base_link`` y while the base
  centre is inside the scenario's passage region (over the whole run when it has none; null when the
  base never entered it).
- Effort (issue 14): ``human_work_per_m_jpm`` = ``human_work_j`` / ``distance_m`` (null below 0.1 m);
  ``cruise_mean_human_force_n`` and ``cruise_mean_base_speed_mps``, the means while the leader
  means to walk at full speed (``human_intent_speed_mps`` ≥ 99 % of its largest value; null for a
  force profile); ``time_to_complete_s``, the first time from which the base centre stays inside
  the success region to the end (null when it is not there at the end or there is none);
  ``stop_overshoot_m``, at each stop of the leader (their intended speed reaching 0 after walking,
  until they walk again or the run ends), the farthest the base moves on along the partner's last
  walking direction minus the farthest the partner does, the largest over the stops (null without
  a stop); ``stop_overshoot_pull_m`` and ``stop_overshoot_push_m`` the same over the stops of one
  kind: a pull stop has the partner ahead of the base along their walking direction (walking away,
  the hand spring stretched), a push stop the base ahead (the partner walks toward it, pushing).
  Compare two controllers stop kind by stop kind: a run that never completes a push stop has
  no push figure, and its largest overshoot is then a pull stop's; ``hf_force_index``, the share
  of the effort force's power (x and y; the line through the run's first and last sample and the
  mean removed, so that the record's seam is not read as a step) above 2 Hz, and
  ``hf_force_rms_n`` the RMS of that part [N]; ``tank_min_j``, the lowest level of the variable
  admittance's energy tank (the runner makes it null when the law is off);
  ``max_abs_yaw_rad`` and ``max_lateral_drift_m``, the largest base heading change and distance
  from the start line (start position along the start heading).
- ``control_step_p50_us``/``_p99_us``: wall time of ``Controller.step``; ``realtime_factor``:
  simulated time / wall time of the control loop (model building and settling excluded).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from loadshare.sim.scenario import Scenario

METRIC_KEYS = (
    "scenario",
    "controller",
    "collided",
    "contacts",
    "min_clearance_m",
    "success",
    "duration_s",
    "distance_m",
    "peak_base_speed_mps",
    "final_base_speed_mps",
    "mean_human_force_n",
    "peak_human_force_n",
    "human_work_j",
    "obstacle_braking_work_j",
    "lateral_oscillation_rms_mps",
    "human_work_per_m_jpm",
    "cruise_mean_human_force_n",
    "cruise_mean_base_speed_mps",
    "time_to_complete_s",
    "stop_overshoot_m",
    "stop_overshoot_pull_m",
    "stop_overshoot_push_m",
    "hf_force_index",
    "hf_force_rms_n",
    "tank_min_j",
    "max_abs_yaw_rad",
    "max_lateral_drift_m",
    "control_step_p50_us",
    "control_step_p99_us",
    "realtime_factor",
)


CONTACT_PARTS = ("base", "board", "arm")


def contact_part(body: str) -> str:
    """The part of the robot (:data:`CONTACT_PARTS`) a body of a contact pair belongs to."""
    return {"base_link": "base", "board": "board"}.get(body, "arm")


def contact_onsets_by_part(pairs: Any) -> dict[str, int]:
    """``{part}_contacts``: onsets of (body, obstacle) pairs per part, from the per-step
    ``contact_pairs`` strings (``body|obstacle`` joined by ``;``)."""
    out = dict.fromkeys((f"{p}_contacts" for p in CONTACT_PARTS), 0)
    previous: set[str] = set()
    for entry in pairs:
        now = set(str(entry).split(";")) - {""}
        for pair in now - previous:
            out[f"{contact_part(pair.split('|', 1)[0])}_contacts"] += 1
        previous = now
    return out


def _f(x: float | np.floating[Any]) -> float:
    return float(round(float(x), 9))


def compute_metrics(
    rec: Mapping[str, NDArray[Any]],
    scenario: Scenario,
    *,
    controller: str,
    wall_time_s: float,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The metrics of one run (every key of :data:`METRIC_KEYS`, plus a few more).

    Args:
        rec: the recording arrays (see :mod:`loadshare.sim.runner`).
        scenario: the scenario that was run.
        controller: name of the obstacle model (the ``controller`` key).
        wall_time_s: wall-clock duration of the run [s].
        extra: further keys to include.
    """
    t = rec["t_s"]
    n = t.size
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    duration = float(n * dt)
    pose = rec["base_pose_odom"]
    twist = rec["base_twist_base"]
    speed = np.hypot(twist[:, 0], twist[:, 1]) if n else np.zeros(0)
    last = t >= (t[-1] - 1.0 + 1e-9) if n else np.zeros(0, dtype=bool)
    effort = rec["human_force_odom"]
    f_mag = np.linalg.norm(effort, axis=1) if n else np.zeros(0)
    power = np.einsum("ij,ij->i", effort, rec["board_end_velocity_odom"]) if n else np.zeros(0)
    onsets = int(rec["contact_onsets"].sum())
    collided = bool(rec["contact_count"].max() > 0) if n else False
    clearance = rec["clearance_m"]
    final_xy = pose[-1, :2] if n else np.asarray(scenario.start_pose_odom[:2])
    in_region = scenario.success_region is None or bool(
        scenario.success_region.contains(float(final_xy[0]), float(final_xy[1]))
    )
    if scenario.passage_region is not None and n:
        inside = np.asarray(scenario.passage_region.contains(pose[:, 0], pose[:, 1]), dtype=bool)
        lateral = _f(np.sqrt(np.mean(twist[inside, 1] ** 2))) if inside.any() else None
    else:
        lateral = _f(np.sqrt(np.mean(twist[:, 1] ** 2))) if n else None
    # The controller's F_obs is in in-process recordings; a ROS bridge's recording has no such
    # signal (the node publishes it on its own topic): then these metrics are null.
    has_obs = "wrench_obs" in rec
    obstacle_power = np.einsum("ij,ij->i", rec["wrench_obs"], twist) if has_obs and n else np.zeros(0)
    steps = rec["control_step_us"]
    out: dict[str, Any] = {
        "scenario": scenario.name,
        "controller": controller,
        "collided": collided,
        "contacts": onsets,
        "min_clearance_m": _f(clearance.min()) if n else None,
        "success": bool(in_region and not collided and n > 0),
        "duration_s": _f(duration),
        "distance_m": _f(np.sum(np.hypot(np.diff(pose[:, 0]), np.diff(pose[:, 1]))))
        if n > 1
        else 0.0,
        "peak_base_speed_mps": _f(speed.max()) if n else 0.0,
        "final_base_speed_mps": _f(speed[last].mean()) if n else 0.0,
        "mean_human_force_n": _f(f_mag.mean()) if n else 0.0,
        "peak_human_force_n": _f(f_mag.max()) if n else 0.0,
        "human_work_j": _f(np.sum(power) * dt) if n else 0.0,
        "lateral_oscillation_rms_mps": lateral,
        "control_step_p50_us": _f(np.percentile(steps, 50)) if n else None,
        "control_step_p99_us": _f(np.percentile(steps, 99)) if n else None,
        "realtime_factor": _f(duration / wall_time_s) if wall_time_s > 0 else None,
        "min_base_clearance_m": _f(rec["clearance_base_m"].min()) if n else None,
        "min_board_clearance_m": _f(rec["clearance_board_m"].min()) if n else None,
        "final_base_clearance_m": _f(rec["clearance_base_m"][-1]) if n else None,
        "obstacle_work_j": _f(np.sum(obstacle_power) * dt) if has_obs else None,
        "obstacle_braking_work_j": (
            _f(-np.sum(np.minimum(obstacle_power, 0.0)) * dt) if has_obs else None
        ),
        "final_base_pose_odom": [_f(v) for v in final_xy] + ([_f(pose[-1, 2])] if n else []),
    }
    if "contact_pairs" in rec:
        out.update(contact_onsets_by_part(rec["contact_pairs"]))
    out.update(effort_metrics(rec, scenario, out["distance_m"], out["human_work_j"]))
    if extra:
        out.update(extra)
    return out


HF_CUTOFF_HZ = 2.0  # [Hz] force power above this counts as oscillation (hf_force_index)


def _end_matched(force_xy: NDArray[Any]) -> NDArray[Any] | None:
    """(N, k) the force with the straight line from its first to its last sample taken out.

    The DFT treats a record as one period of a periodic signal, so a run that ends at another force
    than it began (a partner still pulling at the end) is read as a step at the seam, and a step's
    power spreads over every frequency (∝ 1/f²): leakage, not oscillation. A record of T = 19 s
    whose force ends 1.25 N above its start gets 0.046 N RMS above 2 Hz from the seam alone. With
    the line through the end points removed the ends meet; the trend it removes lies below
    1/T, far under the cutoff. None for fewer than 4 samples.
    """
    f = np.asarray(force_xy, dtype=float)
    if f.ndim == 1:
        f = f[:, None]
    n = f.shape[0]
    if n < 4:
        return None
    ramp = (np.arange(n, dtype=float) / (n - 1))[:, None]
    return f - (f[0] + ramp * (f[-1] - f[0]))


def hf_force_index(force_xy: NDArray[Any], dt_s: float, cutoff_hz: float = HF_CUTOFF_HZ) -> float | None:
    """Share of the power of a force signal (ends matched, mean removed, components summed) above
    ``cutoff_hz``.

    Args:
        force_xy: (N, k) force samples at the period ``dt_s`` [N].
        dt_s: sample period [s].
        cutoff_hz: [Hz].

    Returns:
        A number in [0, 1], or None for fewer than 4 samples or a signal that is a straight line.
    """
    f = _end_matched(force_xy)
    if f is None or dt_s <= 0.0:
        return None
    spec = np.abs(np.fft.rfft(f - f.mean(axis=0), axis=0)) ** 2
    freq = np.fft.rfftfreq(f.shape[0], dt_s)
    total = float(spec[1:].sum())
    if total <= 1e-18 * f.shape[0] ** 2:  # an RMS below about 1e-9 N: nothing left but rounding
        return None
    return float(spec[freq > cutoff_hz].sum() / total)


def hf_force_rms(force_xy: NDArray[Any], dt_s: float, cutoff_hz: float = HF_CUTOFF_HZ) -> float:
    """RMS [N] of the part of a force signal above ``cutoff_hz`` (ends matched as in
    :func:`hf_force_index`, components summed; Parseval)."""
    f = _end_matched(force_xy)
    if f is None or dt_s <= 0.0:
        return 0.0
    n = f.shape[0]
    spec = np.fft.rfft(f - f.mean(axis=0), axis=0)
    freq = np.fft.rfftfreq(n, dt_s)
    weight = np.where((freq == 0.0) | ((n % 2 == 0) & (freq == freq[-1])), 1.0, 2.0)
    power = (weight[:, None] * np.abs(spec) ** 2)[freq > cutoff_hz].sum() / (n * n)
    return float(np.sqrt(power))


def _wrap(a: NDArray[Any]) -> NDArray[Any]:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _stop_overshoots(rec: Mapping[str, NDArray[Any]]) -> list[tuple[str, float]]:
    """(kind, overshoot [m]) of each stop of the leader, in order; kind is "pull" or "push"."""
    intent = rec["human_intent_speed_mps"]
    body, base = rec["human_body_position_odom"], rec["base_pose_odom"][:, :2]
    walking = intent > 0.0
    stops: list[tuple[str, float]] = []
    k = 1
    n = intent.size
    while k < n:
        if walking[k - 1] and not walking[k]:
            end = k
            while end < n and not walking[end]:
                end += 1
            back = max(0, k - 50)
            d = body[k] - body[back]
            norm = float(np.hypot(d[0], d[1]))
            if norm > 1e-6:
                u = d / norm  # the partner's last walking direction
                kind = "pull" if float((body[k] - base[k]) @ u) > 0.0 else "push"
                robot = float(np.max((base[k:end] - base[k]) @ u))
                partner = float(np.max((body[k:end] - body[k]) @ u))
                stops.append((kind, robot - partner))
            k = end
        k += 1
    return stops


def effort_metrics(
    rec: Mapping[str, NDArray[Any]], scenario: Scenario, distance_m: float, work_j: float
) -> dict[str, Any]:
    """The issue-14 effort metrics of a recording (see the module docstring)."""
    t = rec["t_s"]
    n = t.size
    keys = ("human_work_per_m_jpm", "cruise_mean_human_force_n", "cruise_mean_base_speed_mps",
            "time_to_complete_s", "stop_overshoot_m", "stop_overshoot_pull_m",
            "stop_overshoot_push_m", "hf_force_index", "hf_force_rms_n",
            "tank_min_j",
            "max_abs_yaw_rad", "max_lateral_drift_m")
    out: dict[str, Any] = dict.fromkeys(keys)
    if n < 2:
        return out
    dt = float(t[1] - t[0])
    effort = rec["human_force_odom"]
    f_mag = np.linalg.norm(effort, axis=1)
    twist, pose = rec["base_twist_base"], rec["base_pose_odom"]
    speed = np.hypot(twist[:, 0], twist[:, 1])
    if distance_m >= 0.1:
        out["human_work_per_m_jpm"] = _f(work_j / distance_m)
    intent = rec.get("human_intent_speed_mps")
    if intent is not None and intent.size == n and float(intent.max()) > 0.0:
        cruise = intent >= 0.99 * float(intent.max())
        out["cruise_mean_human_force_n"] = _f(f_mag[cruise].mean())
        out["cruise_mean_base_speed_mps"] = _f(speed[cruise].mean())
        stops = _stop_overshoots(rec)
        for key, kinds in (("stop_overshoot_m", ("pull", "push")),
                           ("stop_overshoot_pull_m", ("pull",)),
                           ("stop_overshoot_push_m", ("push",))):
            of_kind = [overshoot for kind, overshoot in stops if kind in kinds]
            out[key] = _f(max(of_kind)) if of_kind else None
    region = scenario.success_region
    if region is not None:
        inside = np.asarray(region.contains(pose[:, 0], pose[:, 1]), dtype=bool)
        if inside[-1]:
            outside = np.flatnonzero(~inside)
            first = 0 if outside.size == 0 else int(outside[-1]) + 1
            out["time_to_complete_s"] = _f(t[first])
    hf = hf_force_index(effort[:, :2], dt)
    out["hf_force_index"] = None if hf is None else _f(hf)
    out["hf_force_rms_n"] = _f(hf_force_rms(effort[:, :2], dt))
    tank = rec.get("tank_energy_j")
    if tank is not None and tank.size:
        out["tank_min_j"] = _f(tank.min())
    x0, y0, yaw0 = (float(v) for v in pose[0])
    out["max_abs_yaw_rad"] = _f(np.max(np.abs(_wrap(pose[:, 2] - yaw0))))
    lateral = -math.sin(yaw0) * (pose[:, 0] - x0) + math.cos(yaw0) * (pose[:, 1] - y0)
    out["max_lateral_drift_m"] = _f(np.max(np.abs(lateral)))
    return out
