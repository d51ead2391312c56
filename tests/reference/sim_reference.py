"""The simulator's code as it was before its fast paths (tests/sim/test_sim_simulator_reference.py compares them)."""

from __future__ import annotations

import math

import numpy as np

from loadshare.sim.human import LeaderHuman


def reference_poll(queue: list[tuple[float, int, int]], t_now_s: float) -> tuple[list, int | None]:
    """SensorChannel.poll as it was: the remaining queue and the delivered message (or None)."""
    due = [q for q in queue if q[0] <= t_now_s + 1e-12]
    if not due:
        return queue, None
    return [q for q in queue if q[0] > t_now_s + 1e-12], max(due, key=lambda q: (q[0], q[1]))[2]


def reference_leader_update(
    human: LeaderHuman, t_s: float, dt_s: float, end: np.ndarray, v_end: np.ndarray
) -> tuple[np.ndarray, ...]:
    """LeaderHuman.update as it was (numpy scalars), on a copy of the human's state."""
    sp = human.spec
    ex, ey = float(end[0]), float(end[1])
    px, py = float(human._pos[0]), float(human._pos[1])
    ux, uy = px - ex, py - ey
    n = math.hypot(ux, uy)
    ux, uy = ux / n, uy / n
    hx, hy = px - sp.reach_m * ux, py - sp.reach_m * uy
    stretch_m = (hx - ex) * ux + (hy - ey) * uy
    fx = sp.stiffness_npm * (hx - ex) + sp.damping_nspm * (float(human._vel[0]) - float(v_end[0]))
    fy = sp.stiffness_npm * (hy - ey) + sp.damping_nspm * (float(human._vel[1]) - float(v_end[1]))
    f = math.sqrt(fx * fx + fy * fy)
    if f > sp.force_limit_n:
        fx, fy = fx * (sp.force_limit_n / f), fy * (sp.force_limit_n / f)
    support = human._support
    force = np.array([fx + support[0], fy + support[1], support[2]])
    speed = (
        0.0
        if t_s < sp.start_delay_s
        else sp.speed_mps * min(max(1.0 - stretch_m / sp.lag_threshold_m, 0.0), 1.0)
    )
    return force, np.array([hx, hy, human._hand_z]), np.array([px, py]), np.array([speed])
