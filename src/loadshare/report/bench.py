"""Benchmarks of the report tools, for ``loadshare bench``: figures printed, never asserted.

- ``animation_encode_s_per_sim_s``: wall time to draw and encode the top-down MP4 and GIF
  (640×480 at 20 fps, GIF at 10 fps) per simulated second of the run.
- ``report_generation_s``: wall time of :func:`loadshare.report.html.report` on one run folder
  (figures and costmap replay included, the animation excluded).

Without a run folder, a short `frontal` run (``duration_s``) is simulated into a temporary folder
first; its simulation time is not part of either figure.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from loadshare.report.animate import benchmark_animation
from loadshare.report.html import benchmark_report


def report_benchmarks(
    run_dir: str | Path | None = None, duration_s: float = 10.0
) -> dict[str, float]:
    """``animation_encode_s_per_sim_s``, ``report_generation_s`` (and the frame count) for one run.

    Args:
        run_dir: a run folder to measure on; None simulates ``frontal`` for ``duration_s`` first.
        duration_s: length of that simulated run [s].
    """
    if run_dir is not None:
        return _measure(Path(run_dir))
    from loadshare.sim import load_scenario, run_scenario

    with tempfile.TemporaryDirectory(prefix="loadshare-bench-") as tmp:
        run_scenario(load_scenario("frontal").with_duration(duration_s), seed=0, out_dir=tmp)
        return _measure(Path(tmp))


def _measure(run_dir: Path) -> dict[str, float]:
    figures = benchmark_animation(run_dir)
    figures.update(benchmark_report(run_dir))
    return figures
