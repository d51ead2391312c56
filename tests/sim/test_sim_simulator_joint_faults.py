"""Issue 13, item 1 in the simulator: a joint-state fault never swings a position-controlled arm."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from loadshare.sim.runner import run_scenario
from loadshare.sim.scenario import load_scenario
from loadshare.sim.sensors import FaultSpec

FAULT_START_S, FAULT_END_S = 1.1, 1.8


@pytest.mark.parametrize("kind", ["nan", "dropout"])
def test_a_joint_state_fault_with_the_arm_in_position_mode_moves_the_arm_less_than_0_02_rad(
    kind: str,
) -> None:
    # free_x: a 6 N forward pulse at 1.0–1.25 s, so the base is moving when the joint states fail.
    sc = dataclasses.replace(
        load_scenario("free_x").with_duration(2.3),
        faults=(FaultSpec("joints", kind, FAULT_START_S, FAULT_END_S),),
    )
    r = run_scenario(sc, seed=0, record_scans=False, arm_command="position")
    rec = r.recording
    t = rec["t_s"]
    status = np.asarray(rec["status"])
    window = (t >= FAULT_START_S) & (t <= FAULT_END_S + 0.1)
    faulted = np.flatnonzero(window & np.isin(status, ["invalid_input", "stale_input"]))
    assert faulted.size > 0.5 / 0.01  # the stop lasts most of the 0.7 s window
    # From the cycle the fault is detected (a dropout: once the last joint state is older than
    # watchdog.joints_timeout_s) the arm holds: before the fix NaN joints made it swing 1.6 rad.
    first = faulted[0]
    q = rec["joint_positions_rad"]
    moved = np.abs(q[first : faulted[-1] + 1] - q[first]).max()
    assert moved < 0.02, moved
    # and the targets the controller streamed stayed with the arm too
    assert np.abs(rec["joint_targets_rad"][faulted] - q[first]).max() < 0.02
