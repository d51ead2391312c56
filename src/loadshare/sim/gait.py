"""How the ``leader`` partner walks: minimum-jerk starts and stops, stops, reversals, hesitations.

A person walking starts and stops smoothly. Flash & Hogan (1985) found point-to-point hand motion
to minimise the integrated squared jerk; its rest-to-rest solution over a normalised time τ ∈ [0, 1]
has the bell-shaped speed ``v(τ) = v_peak·16 τ² (1 − τ)²``. Its rising half (τ = σ/2) is the start
and its falling half (τ = (1 + σ)/2) the stop used here, with σ = t/T over a start or stop time T:

    start:  v(σ) = V σ² (2 − σ)²          (zero speed and acceleration at σ = 0, V and 0 at σ = 1)
    stop:   v(σ) = V (1 − σ²)²             (V and 0 at σ = 0, zero speed and acceleration at σ = 1)

A stop from V over T covers ``V T ∫₀¹ (1 − σ²)² dσ = (8/15) V T``, so a stop at a point begins
that far before it. The intent profiles (``intent`` of the leader):

- ``steady``: start once after ``start_delay_s``, walk every waypoint, stop at the last one.
- ``stop_and_go``: stop at every waypoint, stand ``pause_s``, start again toward the next one
  (a waypoint behind the partner makes them reverse, walking backwards along the line).
- ``reversing``: walk the waypoints, stop, stand ``pause_s``, walk the same path back to where
  they started, stop.
- ``hesitant``: like ``steady``, with hesitations: at random times (seeded; exponential gaps of
  mean ``hesitation_period_s``) the speed falls to ``hesitation_factor`` of the preferred one for
  ``hesitation_s``, with minimum-jerk transitions of ``hesitation_ramp_s``.

With ``accel_time_s = stop_time_s = 0`` the speed steps (the original leader).

Corners (``turn_radius_m`` of the leader, :func:`round_corners`). A polyline turns its walker's
velocity in one instant: at a right-angle corner walked at 0.8 m/s the body velocity changes by
0.8·√2 = 1.13 m/s in one control period, and the hand's damper (20 N·s/m) puts a 23 N step into
the force on the board. A person turns on an arc instead. With ``turn_radius_m`` = r > 0 every
corner that is not a stop is replaced by the circular arc of radius r tangent to both legs: it
starts a tangent length ``r·tan(θ/2)`` before the corner (θ the turn angle) and ends as far after
it. Where that length exceeds half of either leg it is cut to that half and the radius shrinks to
match, so consecutive arcs never overlap. The arc is walked as a polyline of chords no longer than
``ARC_STEP_M``, which a walker at 1 m/s covers in two control periods (the velocity then turns
by at most ``ARC_STEP_M / r`` rad at a time). A stop keeps its corner: the partner stands there
and turns on the spot. At r = 0 the path is the waypoints, as before.
"""

from __future__ import annotations

import math

import numpy as np

INTENTS = ("steady", "stop_and_go", "reversing", "hesitant")
STOP_DISTANCE_FACTOR = 8.0 / 15.0  # distance of a minimum-jerk stop / (V T)
ARC_STEP_M = 0.02  # [m] longest chord of a rounded corner


def round_corners(
    start_m: tuple[float, float],
    points_m: np.ndarray,
    stops: list[int],
    radius_m: float,
) -> tuple[np.ndarray, list[int]]:
    """The walked path with each corner that is not a stop rounded on an arc (module docstring).

    Args:
        start_m: where the walker stands; the first leg runs from here to ``points_m[0]``.
        points_m: (N, 2) waypoints [m].
        stops: indices into ``points_m`` where the walker stops (their corners are kept).
        radius_m: turn radius [m]; 0 returns the inputs unchanged.

    Returns:
        (M, 2) points and the stop indices into them.
    """
    pts = np.asarray(points_m, dtype=float)
    if radius_m <= 0.0 or len(pts) < 2:
        return pts, list(stops)
    stop_set = set(stops)
    prev = np.asarray(start_m, dtype=float)
    out: list[np.ndarray] = []
    index_of: list[int] = []
    for i, p in enumerate(pts):
        if i in stop_set or i == len(pts) - 1:
            index_of.append(len(out))
            out.append(p)
            prev = p
            continue
        nxt = pts[i + 1]
        leg_in, leg_out = p - prev, nxt - p
        len_in, len_out = math.hypot(*leg_in), math.hypot(*leg_out)
        if len_in < 1e-9 or len_out < 1e-9:
            index_of.append(len(out))
            out.append(p)
            prev = p
            continue
        a, b = leg_in / len_in, leg_out / len_out
        cross = a[0] * b[1] - a[1] * b[0]
        theta = math.atan2(abs(cross), float(a @ b))  # turn angle in [0, π]
        if theta < 1e-6 or theta > math.pi - 1e-6:  # straight on, or a reversal (no arc fits)
            index_of.append(len(out))
            out.append(p)
            prev = p
            continue
        half = math.tan(0.5 * theta)
        tangent_m = min(radius_m * half, 0.5 * len_in, 0.5 * len_out)
        r = tangent_m / half
        left = np.array([-a[1], a[0]]) if cross > 0.0 else np.array([a[1], -a[0]])
        centre = p - tangent_m * a + r * left
        phi0 = math.atan2(*(p - tangent_m * a - centre)[::-1])
        sweep = theta if cross > 0.0 else -theta
        n = max(1, math.ceil(r * theta / ARC_STEP_M))
        index_of.append(len(out) + n // 2)  # (never read: a rounded corner is not a stop)
        for k in range(n + 1):
            phi = phi0 + sweep * k / n
            out.append(centre + r * np.array([math.cos(phi), math.sin(phi)]))
        prev = p
    return np.array(out), [index_of[i] for i in stops]


def min_jerk_start(sigma: float) -> float:
    """Speed fraction σ²(2 − σ)² of a minimum-jerk start at σ = t/T (1 from σ = 1 on)."""
    if sigma >= 1.0:
        return 1.0
    if sigma <= 0.0:
        return 0.0
    return sigma * sigma * (2.0 - sigma) ** 2


def min_jerk_stop(sigma: float) -> float:
    """Speed fraction (1 − σ²)² of a minimum-jerk stop at σ = t/T (0 from σ = 1 on)."""
    if sigma >= 1.0:
        return 0.0
    if sigma <= 0.0:
        return 1.0
    return (1.0 - sigma * sigma) ** 2


def min_jerk_transition(sigma: float) -> float:
    """The minimum-jerk position profile 10σ³ − 15σ⁴ + 6σ⁵ (0 → 1 over σ ∈ [0, 1])."""
    s = min(max(sigma, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def hesitation_windows(
    rng: np.random.Generator, period_s: float, length_s: float, start_s: float, horizon_s: float
) -> list[tuple[float, float]]:
    """Seeded hesitation windows ``(begin, end)`` [s]: exponential gaps of mean ``period_s``."""
    out: list[tuple[float, float]] = []
    t = start_s
    while True:
        t += float(rng.exponential(period_s))
        if t >= horizon_s:
            return out
        out.append((t, t + length_s))
        t += length_s


class Gait:
    """The leader's intended speed over time (see the module docstring).

    The walker calls :meth:`intent_speed` once per step with the remaining path distance to the
    next stop point, walks, then calls :meth:`arrived` when it reached (or ended the stop short of)
    that point.

    Args:
        speed_mps: preferred speed V [m/s].
        accel_time_s: minimum-jerk start time [s] (0: a step).
        stop_time_s: minimum-jerk stop time [s] (0: a step at the point).
        start_delay_s: standing before the first start [s].
        pause_s: standing at an intermediate stop [s].
        hesitations: hesitation windows [s] (``hesitant``); empty otherwise.
        hesitation_factor: speed fraction in a hesitation [-].
        hesitation_ramp_s: transition time into and out of a hesitation [s].
    """

    def __init__(
        self,
        speed_mps: float,
        accel_time_s: float,
        stop_time_s: float,
        start_delay_s: float,
        pause_s: float,
        hesitations: list[tuple[float, float]] | None = None,
        hesitation_factor: float = 1.0,
        hesitation_ramp_s: float = 0.5,
    ) -> None:
        self.speed_mps = speed_mps
        self.accel_time_s = accel_time_s
        self.stop_time_s = stop_time_s
        self.pause_s = pause_s
        self.hesitations = list(hesitations or [])
        self.hesitation_factor = hesitation_factor
        self.hesitation_ramp_s = hesitation_ramp_s
        self._start_at_s = start_delay_s  # when the next start begins
        self._stop_began_s: float | None = None
        self._stop_speed = 0.0

    @property
    def stopping(self) -> bool:
        """Whether a stop is under way."""
        return self._stop_began_s is not None

    def _hesitation(self, t_s: float) -> float:
        ramp = self.hesitation_ramp_s
        for a, b in self.hesitations:
            if a <= t_s < b:
                depth = min_jerk_transition((t_s - a) / ramp) if ramp > 0 else 1.0
                depth = min(depth, min_jerk_transition((b - t_s) / ramp) if ramp > 0 else 1.0)
                return 1.0 - (1.0 - self.hesitation_factor) * depth
        return 1.0

    def intent_speed(self, t_s: float, to_stop_m: float) -> float:
        """The speed the partner means to walk at [m/s] (before slowing down for a lagging robot).

        Args:
            t_s: time [s].
            to_stop_m: path distance to the next stop point [m] (inf when there is none).
        """
        if t_s < self._start_at_s:
            return 0.0
        if self._stop_began_s is not None:
            sigma = (t_s - self._stop_began_s) / self.stop_time_s
            return self._stop_speed * min_jerk_stop(sigma)
        tau = t_s - self._start_at_s
        start = min_jerk_start(tau / self.accel_time_s) if self.accel_time_s > 0.0 else 1.0
        v = self.speed_mps * start * self._hesitation(t_s)
        if self.stop_time_s > 0.0 and to_stop_m <= STOP_DISTANCE_FACTOR * v * self.stop_time_s:
            self._stop_began_s = t_s
            self._stop_speed = v
        return v

    def stop_done(self, t_s: float) -> bool:
        """Whether a stop under way has run its time."""
        return self._stop_began_s is not None and t_s - self._stop_began_s >= self.stop_time_s

    def arrived(self, t_s: float, last: bool) -> None:
        """The partner stands at a stop point: stand ``pause_s`` (for good if ``last``), then start."""
        self._stop_began_s = None
        self._start_at_s = math.inf if last else t_s + self.pause_s
