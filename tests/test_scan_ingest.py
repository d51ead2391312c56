"""``obstacle.scan_ingest = after_commands`` (issue 16): a cycle's new scans reach the obstacle model
and the safety layer after its commands, the same scans to the bit, one control period later.

The inputs here are open loop (the bench moves along a scripted twist, not the commands), so that
two controllers see the same inputs cycle by cycle.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from loadshare.controller import Controller
from loadshare.errors import ParameterError
from loadshare.io_types import ControllerCommands, StatusCode
from loadshare.params import ControllerParams, ObstacleParams
from loadshare.ros.config import load_node_config
from loadshare.ros.node_core import ControllerCore
from loadshare.synthetic import Box2D, SyntheticBench

DT = 0.01
BOXES = [Box2D((1.5, 0.35), (0.3, 0.3)), Box2D((0.0, 1.3), (4.0, 0.1))]
TWIST = np.array([0.25, 0.0, 0.08])  # the scripted base motion [m/s, m/s, rad/s]


def _params(mode: str) -> ControllerParams:
    p = ControllerParams()
    return dataclasses.replace(p, obstacle=dataclasses.replace(p.obstacle, scan_ingest=mode))


@pytest.fixture(scope="module")
def model():
    return Controller(ControllerParams()).robot_model


def _bench(model, boxes=BOXES) -> SyntheticBench:
    bench = SyntheticBench(model=model, boxes=list(boxes), payload=ControllerParams().wrench)
    bench.q_arm = model.nominal_arm_configuration()
    bench.wrench_human_grasp = np.array([12.0, 2.0, 0.0, 0.0, 0.0, 0.3])
    return bench


def _with_scan(k: int) -> bool:
    return k % 3 == 0 or k % 7 == 0  # scans at uneven intervals, now and then two cycles running


def _same(a: ControllerCommands, b: ControllerCommands) -> bool:
    return all(
        np.array_equal(x, y)
        for x, y in (
            (a.twist_base, b.twist_base),
            (a.joint_velocities_radps, b.joint_velocities_radps),
            (a.joint_positions_target_rad, b.joint_positions_target_rad),
            (a.signals.wrench_obs, b.signals.wrench_obs),
        )
    )


def test_the_deferred_scans_reach_the_model_as_the_same_points_to_the_bit(model) -> None:
    deferred = Controller(_params("after_commands"), robot_model=model)
    in_cycle = Controller(_params("in_cycle"), robot_model=model)
    bench = _bench(model)
    seen = 0
    before = in_cycle.obstacles.points_odom.copy()  # the in-cycle model after the previous cycle
    try:
        for k in range(80):
            inputs = bench.inputs(with_scan=_with_scan(k))
            deferred.step(inputs, DT)
            in_cycle.step(inputs, DT)
            # when its commands are out, the deferred model holds what the in-cycle one held a
            # cycle earlier; after the ingest, what it holds now
            np.testing.assert_array_equal(deferred.obstacles.points_odom, before, err_msg=f"{k}")
            deferred.ingest_pending()
            np.testing.assert_array_equal(
                deferred.obstacles.points_odom, in_cycle.obstacles.points_odom, err_msg=f"{k}"
            )
            before = in_cycle.obstacles.points_odom.copy()
            seen = max(seen, len(before))
            bench.apply(TWIST, np.zeros(6), DT)
    finally:
        deferred.close()
        in_cycle.close()
    assert seen > 20  # the boxes were seen


def test_a_cycles_commands_do_not_read_its_own_scan_and_the_next_cycles_do(model) -> None:
    a, b = (Controller(_params("after_commands"), robot_model=model) for _ in range(2))
    bench = _bench(model)
    # the same scene with a box right ahead, shown to b in one cycle only
    extra = _bench(model, [*BOXES, Box2D((0.95, -0.05), (0.12, 0.12))])
    K = 42
    try:
        for k in range(K + 2):
            inputs = bench.inputs(with_scan=_with_scan(k) or k == K)
            inputs_b = inputs
            if k == K:
                extra.pose_odom, extra.q_arm, extra.t_s = bench.pose_odom, bench.q_arm, bench.t_s
                inputs_b = extra.inputs(with_scan=True)
            ca, cb = a.step(inputs, DT), b.step(inputs_b, DT)
            a.ingest_pending()
            b.ingest_pending()
            if k <= K:  # up to and including the cycle of the different scan: the same commands
                assert _same(ca, cb), k
            else:  # the cycle after it reads it: the safety layer slows b for the box
                assert not _same(ca, cb)
                assert cb.signals.safety_scale < ca.signals.safety_scale
                assert np.hypot(*cb.twist_base[:2]) < np.hypot(*ca.twist_base[:2])
            bench.apply(TWIST, np.zeros(6), DT)
    finally:
        a.close()
        b.close()


def test_a_pending_ingest_nobody_called_runs_first_in_the_next_step(model) -> None:
    called = Controller(_params("after_commands"), robot_model=model)
    left = Controller(_params("after_commands"), robot_model=model)
    bench = _bench(model)
    try:
        for k in range(60):
            inputs = bench.inputs(with_scan=_with_scan(k))
            ca, cl = called.step(inputs, DT), left.step(inputs, DT)
            called.ingest_pending()
            called.ingest_pending()  # nothing left: a no-op
            assert _same(ca, cl), k
            bench.apply(TWIST, np.zeros(6), DT)
        assert ca.status.code == StatusCode.OK
    finally:
        called.close()
        left.close()


@pytest.mark.parametrize("mode", ["after_commands", "worker"])
def test_a_deferred_ingest_that_fails_forgets_the_obstacles_and_stops_the_next_cycle(
    model, monkeypatch, mode: str
) -> None:
    c = Controller(_params(mode), robot_model=model)
    bench = _bench(model)
    try:
        for k in range(30):
            c.step(bench.inputs(with_scan=_with_scan(k)), DT)
            c.ingest_pending()
            bench.apply(TWIST, np.zeros(6), DT)
        c.wait_for_ingest()
        assert len(c.obstacles.points_odom) > 0

        def broken(*args, **kwargs):
            raise FloatingPointError("injected failure of the ingest")

        monkeypatch.setattr(c.obstacles, "ingest_scans", broken)
        cmd = c.step(bench.inputs(with_scan=True), DT)
        assert cmd.status.code == StatusCode.OK  # this cycle's commands went out before it
        c.ingest_pending()  # never raises
        c.wait_for_ingest()  # (worker: the failure happened in its thread)
        assert len(c.obstacles.points_odom) == 0  # forgotten, as a failed cycle forgets them
        monkeypatch.undo()
        bench.apply(TWIST, np.zeros(6), DT)
        cmd = c.step(bench.inputs(with_scan=False), DT)
        assert cmd.status.code == StatusCode.INVALID_INPUT and cmd.status.inputs == ("controller",)
        assert "scan ingest failed: FloatingPointError" in cmd.status.message
        for _ in range(5):  # the next scans go in again and the stop ends
            bench.apply(TWIST, np.zeros(6), DT)
            cmd = c.step(bench.inputs(with_scan=True), DT)
            c.ingest_pending()
        c.wait_for_ingest()
        assert cmd.status.code == StatusCode.OK and len(c.obstacles.points_odom) > 0
    finally:
        c.close()


def test_the_node_core_ingests_after_the_commands_before_it_reports(model) -> None:
    config = load_node_config()
    config = dataclasses.replace(config, controller=_params("after_commands"))
    core = ControllerCore(config, Controller(config.controller, robot_model=model))
    bench = _bench(model)
    try:
        counts = []
        for _ in range(2):  # the memory keeps a point once a second scan confirms it
            inputs = bench.inputs(with_scan=True)
            core.put_wrench(inputs.wrench)
            core.inputs.odometry.put(inputs.odometry)
            core.put_joints(inputs.joints.stamp_s, lambda inputs=inputs: inputs.joints)
            assert inputs.scan is not None
            core.put_scan(core.inputs.scan, inputs.scan.stamp_s, lambda inputs=inputs: inputs.scan)
            c = core.step(bench.t_s)
            assert c.status.code == StatusCode.OK
            counts.append(len(core.controller.obstacles.points_odom))  # after the commands
            core.report(c)
            counts.append(len(core.controller.obstacles.points_odom))  # after the report
            bench.apply(np.zeros(3), np.zeros(6), DT)
        # the second scan: not yet in the model when the commands are out, in it after the report
        assert counts[:3] == [0, 0, 0] and counts[3] > 0
    finally:
        core.controller.close()


def test_the_mode_is_a_checked_choice() -> None:
    assert ObstacleParams().scan_ingest == "in_cycle"  # the default: the thesis' order
    assert ObstacleParams(scan_ingest="worker").scan_ingest == "worker"
    with pytest.raises(ParameterError, match="scan_ingest"):
        ObstacleParams(scan_ingest="later")


def test_the_worker_gives_the_commands_and_the_points_of_after_commands_to_the_bit(model) -> None:
    """``scan_ingest = worker``: ``ingest_pending`` hands the scans to a background thread and the
    next step waits for it, so every command and the obstacle points after each wait are
    ``after_commands``'s; the caller's own work overlaps the ingest (here a busy wait)."""
    worker = Controller(_params("worker"), robot_model=model)
    deferred = Controller(_params("after_commands"), robot_model=model)
    bench = _bench(model)
    handed = 0
    try:
        for k in range(90):
            inputs = bench.inputs(with_scan=_with_scan(k))
            cw, cd = worker.step(inputs, DT), deferred.step(inputs, DT)
            assert _same(cw, cd), k
            assert cw.status.code == cd.status.code, k
            worker.ingest_pending()
            handed += worker._worker is not None and worker._worker.busy
            deferred.ingest_pending()
            sum(i * 0.5 for i in range(2000))  # the caller goes on meanwhile
            worker.wait_for_ingest()
            np.testing.assert_array_equal(worker.obstacles.points_odom, deferred.obstacles.points_odom)
            np.testing.assert_array_equal(worker._filter_points_odom, deferred._filter_points_odom)
            bench.apply(TWIST, np.zeros(6), DT)
        assert not cw.status.is_fault and len(worker.obstacles.points_odom) > 20
        assert handed > 10  # the ingest ran in the thread, beside the caller
        worker.reset()  # waits for the worker, then forgets
        assert len(worker.obstacles.points_odom) == 0
    finally:
        worker.close()
        deferred.close()
    assert worker._worker is None  # closed: the thread is gone



def test_a_worker_controller_left_unclosed_is_collected_and_its_thread_ends(model) -> None:
    """The worker thread holds no reference to its controller between jobs: a controller nobody
    closed is garbage-collected, and its finalizer ends the thread."""
    import gc
    import threading
    import weakref

    c = Controller(_params("worker"), robot_model=model)
    bench = _bench(model)
    for k in range(6):
        c.step(bench.inputs(with_scan=_with_scan(k)), DT)
        c.ingest_pending()
        bench.apply(TWIST, np.zeros(6), DT)
    c.wait_for_ingest()
    assert c._worker is not None
    thread = c._worker._thread
    c.obstacles.close()  # (the costmap's own update thread; not what this test is about)
    ref = weakref.ref(c)
    del c
    gc.collect()
    assert ref() is None
    thread.join(5.0)
    assert not thread.is_alive() and thread not in threading.enumerate()
