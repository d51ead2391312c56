"""The report tools on a real simulator run (the `frontal` scenario, shortened)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from loadshare.report.costmap_replay import CostmapReplay
from loadshare.report.plots import PLOT_FILES, plot_costmap, write_plots
from loadshare.report.rundata import load_run


@pytest.fixture(scope="module")
def frontal_result(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """12 s of `frontal`: the box enters the costmap window at about 8 s, F_obs becomes non-zero."""
    from loadshare.sim import load_scenario, run_scenario

    out = tmp_path_factory.mktemp("frontal")
    return run_scenario(load_scenario("frontal").with_duration(12.0), seed=0, out_dir=out), out


def test_replayed_costmap_reproduces_the_controllers_obstacle_force(
    frontal_result: tuple[Any, Path],
) -> None:
    from loadshare.obstacles.thesis_force import thesis_obstacle_force

    run = load_run(frontal_result[0])
    replay = CostmapReplay(run)
    assert replay.source == "scans"
    k_obs = float(run.meta["params"]["obstacle"]["k_obs"])
    t = run.t_s
    nonzero = 0
    stamps = run["scan_t_s"]
    for u in range(1, len(stamps)):
        # the controller reads a scan's map from the next cycle on (costmap.map_latency_cycles =
        # 1): the cycle that receives scan u still reads the map of the scans up to u − 1
        replay.at(float(stamps[u - 1]))
        k = int(np.searchsorted(t, stamps[u] - 1e-9))  # the control cycle that received scan u
        if k >= len(t):
            break
        f_obs = thesis_obstacle_force(replay.costmap, run["scan_pose_odom"][u], k_obs)
        np.testing.assert_allclose(f_obs, run["wrench_obs"][k], rtol=0, atol=1e-12)
        nonzero += bool(np.any(f_obs != 0.0))
    assert nonzero > 20  # the comparison covered the approach to the box, not just free space


def test_plots_of_a_simulator_result_are_written_and_show_the_box(
    frontal_result: tuple[Any, Path],
) -> None:
    result, out = frontal_result
    paths = write_plots(result, out)
    assert [p.name for p in paths] == list(PLOT_FILES) and all(p.parent == out for p in paths)
    drawn = plot_costmap(load_run(out))
    box = result.recording.meta["obstacles"][0]
    face_x = box["center_m"][0] - box["half_extents_m"][0]
    lethal = np.argwhere(drawn.snapshot.grid == 100)
    xs = drawn.snapshot.origin_m[0] + (lethal[:, 1] + 0.5) * drawn.snapshot.resolution_m
    # the scanned box face, within the LIDAR's noise (±40 mm) and one cell
    assert len(xs) > 5 and np.median(xs) == pytest.approx(face_x, abs=0.07)
