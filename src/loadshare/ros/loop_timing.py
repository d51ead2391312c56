"""Timing of the control loop for the status topic: achieved rate, jitter, step cost, overruns.

A cycle's wall time and the control thread's CPU time over it (``time.thread_time``) are kept side
by side: a cycle whose wall time far exceeds its CPU time spent the difference waiting (for a core
taken by another process, for the GIL held by rospy's receive threads, or in a blocking write), not
computing.
"""

from __future__ import annotations

import numpy as np


def percentile_of_sorted(a_sorted: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of an ascending array, numpy's default ("linear") definition.

    One interpolation between neighbours of a sorted window, instead of ``np.percentile``'s
    partition per call (about 80 µs each on numpy 2 for 500 samples; this is about 5 µs).
    """
    n = a_sorted.shape[0]
    return float(np.interp(q / 100.0 * (n - 1), np.arange(n), a_sorted))


class LoopTiming:
    """Rolling statistics of the last ``window`` cycles (wall clock).

    Args:
        nominal_period_s: the configured control period [s].
        window: number of cycles the statistics cover.
    """

    def __init__(self, nominal_period_s: float, window: int = 500) -> None:
        self.nominal_period_s = float(nominal_period_s)
        self._window = int(window)
        # ring buffers: slot k % window holds cycle k's figure; NaN = no CPU time measured
        self._periods_s = np.zeros(self._window)
        self._steps_s = np.zeros(self._window)
        self._step_cpu_s = np.full(self._window, np.nan)
        self._n_periods = 0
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
            self._periods_s[self._n_periods % self._window] = start_wall_s - self._last_start_s
            self._n_periods += 1
        self._last_start_s = start_wall_s
        slot = self.cycles % self._window
        self._steps_s[slot] = step_duration_s
        self._step_cpu_s[slot] = np.nan if step_cpu_s is None else step_cpu_s
        self.cycles += 1
        if step_duration_s > self.nominal_period_s:
            self.overruns += 1

    def summary(self, every: int = 1) -> dict[str, float | int]:
        """Achieved rate [Hz], period jitter (std) and max [ms], step p50/p99/max [ms], the step's
        CPU time p50/p99 [ms] (``step_cpu_ms_*``), counters.

        Args:
            every: recompute the statistics only every ``every`` cycles (the status topic does not
                need them fresher than a few cycles).
        """
        if self._cached is not None and self.cycles - self._cached_at < every:
            return {**self._cached, "cycles": self.cycles, "overruns": self.overruns}
        self._cached_at = self.cycles
        self._cached = self._compute()
        return dict(self._cached)

    def _compute(self) -> dict[str, float | int]:
        out: dict[str, float | int] = {"cycles": self.cycles, "overruns": self.overruns}
        if self._n_periods:
            p = self._periods_s[: min(self._n_periods, self._window)]
            mean = float(p.mean())
            out["rate_hz"] = 1.0 / mean if mean > 0 else 0.0
            out["period_jitter_ms"] = float(1e3 * p.std())
            out["period_max_ms"] = float(1e3 * p.max())
        n = min(self.cycles, self._window)
        if n:
            s = np.sort(self._steps_s[:n])
            out["step_ms_p50"] = 1e3 * percentile_of_sorted(s, 50)
            out["step_ms_p99"] = 1e3 * percentile_of_sorted(s, 99)
            out["step_ms_max"] = float(1e3 * s[-1])
        cpu = self._step_cpu_s[:n]
        cpu = cpu[~np.isnan(cpu)]  # the cycles with a CPU time
        if cpu.size:
            c = np.sort(cpu)
            out["step_cpu_ms_p50"] = 1e3 * percentile_of_sorted(c, 50)
            out["step_cpu_ms_p99"] = 1e3 * percentile_of_sorted(c, 99)
        return out
