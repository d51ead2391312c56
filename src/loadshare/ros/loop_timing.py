"""Timing of the control loop for the status topic: achieved rate, jitter, step cost, overruns.

A cycle's wall time and the control thread's CPU time over it (``time.thread_time``) are kept side
by side: a cycle whose wall time far exceeds its CPU time spent the difference waiting (for a core
taken by another process, for the GIL held by rospy's receive threads, or in a blocking write), not
computing.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class LoopTiming:
    """Rolling statistics of the last ``window`` cycles (wall clock).

    Args:
        nominal_period_s: the configured control period [s].
        window: number of cycles the statistics cover.
    """

    def __init__(self, nominal_period_s: float, window: int = 500) -> None:
        self.nominal_period_s = float(nominal_period_s)
        self._periods_s: deque[float] = deque(maxlen=window)
        self._steps_s: deque[float] = deque(maxlen=window)
        self._step_cpu_s: deque[float] = deque(maxlen=window)
        self._last_start_s: float | None = None
        self.cycles = 0
        self.overruns = 0
        self._cached: dict[str, float | int] | None = None
        self._cached_at = 0

    def record(self, start_wall_s: float, step_duration_s: float,
               step_cpu_s: float | None = None) -> None:
        """One cycle that started at ``start_wall_s`` and took ``step_duration_s`` (wall clock), of
        which the control thread computed ``step_cpu_s`` (its CPU time; None: not measured)."""
        if self._last_start_s is not None:
            self._periods_s.append(start_wall_s - self._last_start_s)
        self._last_start_s = start_wall_s
        self._steps_s.append(step_duration_s)
        if step_cpu_s is not None:
            self._step_cpu_s.append(step_cpu_s)
        self.cycles += 1
        if step_duration_s > self.nominal_period_s:
            self.overruns += 1

    def summary(self, every: int = 1) -> dict[str, float | int]:
        """Achieved rate [Hz], period jitter (std) and max [ms], step p50/p99/max [ms], the step's
        CPU time p50/p99 [ms] (``step_cpu_ms_*``), counters.

        Args:
            every: recompute the statistics only every ``every`` cycles (the percentiles cost about
                0.1 ms; the status topic does not need them fresher than a few cycles).
        """
        if self._cached is not None and self.cycles - self._cached_at < every:
            return {**self._cached, "cycles": self.cycles, "overruns": self.overruns}
        self._cached_at = self.cycles
        self._cached = self._compute()
        return dict(self._cached)

    def _compute(self) -> dict[str, float | int]:
        out: dict[str, float | int] = {"cycles": self.cycles, "overruns": self.overruns}
        if self._periods_s:
            p = np.asarray(self._periods_s)
            out["rate_hz"] = float(1.0 / p.mean()) if p.mean() > 0 else 0.0
            out["period_jitter_ms"] = float(1e3 * p.std())
            out["period_max_ms"] = float(1e3 * p.max())
        if self._steps_s:
            s = np.asarray(self._steps_s)
            out["step_ms_p50"] = float(1e3 * np.percentile(s, 50))
            out["step_ms_p99"] = float(1e3 * np.percentile(s, 99))
            out["step_ms_max"] = float(1e3 * s.max())
        if self._step_cpu_s:
            cpu = np.asarray(self._step_cpu_s)
            out["step_cpu_ms_p50"] = float(1e3 * np.percentile(cpu, 50))
            out["step_cpu_ms_p99"] = float(1e3 * np.percentile(cpu, 99))
        return out
