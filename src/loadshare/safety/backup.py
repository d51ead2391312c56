"""Verification of a base command by its braking maneuver: can the base still stop clear of every point?

The backup maneuver of a command ``u = (vx, vy, wz)``: hold it for ``τ`` (the delay, at least one
control period), then step the linear velocity down along its direction by ``a dt`` and the yaw
rate by ``α dt`` every period until both are zero. The poses along it follow exactly from the
piecewise-constant twists (the SE(2) exponential). A command is safe when the clearance of the
footprint to every point stays at or above a threshold over the whole maneuver.

Why this makes the filter's guarantee inductive: the maneuver of ``brake(u)`` — ``u`` stepped down
once — is the tail of the maneuver of ``u``. So if the command of the previous period was verified,
``brake(previous)`` is safe now (for static points), and a safe command always exists.

The maneuver is checked at sample poses; between two samples no point of the footprint moves more
than the swept length ``|v| Δt + R |wz| Δt`` (R: the footprint's circumradius), so requiring half
of that extra clearance at the samples covers the continuous motion.
"""

from __future__ import annotations

import math

import numpy as np

from loadshare.io_types import FloatArray
from loadshare.safety._backup_kernels import brake_step, clearance_bound, maneuver_poses

MAX_STEPS = 400  # braking periods simulated at most (4 s at 100 Hz: more than any stop needs)
COARSE_SAMPLES = 6  # poses every point is checked at
MAX_SAMPLES = 64  # poses the doubtful points are checked at (the sweep margin grows beyond)


def backup_poses(twist: FloatArray, dt_s: float, hold_s: float, decel: float,
                 yaw_decel: float) -> tuple[FloatArray, FloatArray]:
    """Poses of the braking maneuver of ``twist``, relative to the present base pose.

    Args:
        twist: (3,) command (vx, vy, wz) in ``base_link`` [m/s, m/s, rad/s].
        dt_s: control period [s] (each braking step lasts this long).
        hold_s: time the command is held before braking starts [s].
        decel: linear deceleration along the velocity's direction [m/s²].
        yaw_decel: yaw deceleration [rad/s²].

    Returns:
        (poses (n, 3) of (x, y, yaw) at the end of each step, starting with the present (0, 0, 0);
        swept length (n,) [m/m of lever]: cumulative ``|v| t`` and ``|wz| t`` pairs as (n, 2)).
    """
    # Exact displacement in the frame at the start of each step for a constant twist:
    # ∫ R(ω t) dt over the step, i.e. (sin(ωT)/ω, (1 − cos(ωT))/ω), and (T, 0) for ω = 0 (a
    # compiled loop: the maneuver is a few hundred steps of scalar arithmetic).
    return maneuver_poses(float(twist[0]), float(twist[1]), float(twist[2]), float(dt_s),
                         float(hold_s), float(decel), float(yaw_decel), MAX_STEPS)


def backup_clearance(twist: FloatArray, points: FloatArray, half_extents_m: tuple[float, float],
                     dt_s: float, hold_s: float, decel: float, yaw_decel: float,
                     center_xy_m: tuple[float, float] = (0.0, 0.0), yaw_rad: float = 0.0,
                     threshold_m: float | None = None) -> float:
    """A lower bound of the clearance of a rectangle to ``points`` over the braking maneuver [m].

    Every point is checked at a few poses evenly spaced in swept length; the points whose bound then
    falls below ``threshold_m`` (all points when it is None) are checked again at every pose, so
    the answer is tight where it matters and cheap elsewhere.

    Args:
        twist: (3,) command in ``base_link`` [m/s, m/s, rad/s].
        points: (M, 2) obstacle points in the present ``base_link`` [m] (static).
        half_extents_m: rectangle half-extents [m].
        dt_s, hold_s, decel, yaw_decel: see :func:`backup_poses`.
        center_xy_m, yaw_rad: the rectangle's pose in ``base_link`` (default: the footprint).
        threshold_m: only bounds below this need to be exact (a pass/fail test).

    Returns:
        The bound (inf without points); when ``threshold_m`` is given, any value ≥ it means "safe".
    """
    if points.shape[0] == 0:
        return math.inf
    poses, sweep = backup_poses(twist, dt_s, hold_s, decel, yaw_decel)
    hx, hy = half_extents_m
    radius = math.hypot(*center_xy_m) + math.hypot(hx, hy)
    # A compiled loop. With a threshold: the rectangle stays inside the circle of ``radius`` about
    # the base origin, which moves only with the linear part, so points farther than radius +
    # threshold from that path (less its sampling margin) are safe whatever the rotation (spinning
    # in place skips them all). The rest is checked at about COARSE_SAMPLES poses evenly spaced in
    # swept length ``|v| t + radius |wz| t``, less half the largest step between them; the doubtful
    # ones again at MAX_SAMPLES poses. The rectangle's pose along the maneuver is the base pose
    # composed with its fixed offset.
    return float(clearance_bound(poses, sweep, np.ascontiguousarray(points, dtype=np.float64),
                                 float(hx), float(hy), float(center_xy_m[0]), float(center_xy_m[1]),
                                 float(yaw_rad), radius, threshold_m is not None,
                                 0.0 if threshold_m is None else float(threshold_m),
                                 COARSE_SAMPLES, MAX_SAMPLES))


def brake_once(twist: FloatArray, dt_s: float, decel: float, yaw_decel: float) -> FloatArray:
    """The command one period later on the braking maneuver of ``twist`` (its first braking step)."""
    t = np.asarray(twist, dtype=np.float64)
    return np.array(brake_step(float(t[0]), float(t[1]), float(t[2]), float(dt_s), float(decel),
                               float(yaw_decel)))
