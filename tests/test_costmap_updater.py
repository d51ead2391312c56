"""The costmap's update thread (loadshare.costmap.updater): the same maps as inline updates, to the
bit; a scan's map published exactly one cycle late; reset, close, growth and a dead thread."""

from __future__ import annotations

import gc
import threading
import time

import numpy as np
import pytest

from loadshare.costmap import Costmap
from loadshare.costmap.updater import CostmapUpdater
from loadshare.errors import ParameterError
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams

_ANGLE_MIN = -2.356194490192345
_INCREMENT = 0.004363323129985824

pytestmark = pytest.mark.skipif(
    not CostmapUpdater(CostmapParams()).threaded, reason="no POSIX semaphores: updates run inline"
)


def _scan(ranges: np.ndarray, stamp_s: float = 0.0, increment: float = _INCREMENT) -> ScanInput:
    return ScanInput(
        ranges_m=ranges,
        angle_min_rad=_ANGLE_MIN,
        angle_increment_rad=increment,
        range_min_m=0.06,
        range_max_m=10.0,
        stamp_s=stamp_s,
        frame="laser",
    )


def _random_scan(rng: np.random.Generator, n: int = 1081) -> ScanInput:
    r = rng.uniform(0.1, 4.0, n)
    r[rng.random(n) < 0.05] = np.inf
    r[rng.random(n) < 0.02] = np.nan
    r[rng.random(n) < 0.03] = 0.02
    return _scan(r.astype(np.float32))


def _state(cm: Costmap) -> bytes:
    return cm.costs.tobytes() + cm.obstacle_layer.tobytes() + cm.origin_m.tobytes()


def _threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "loadshare-costmap"]


def test_threaded_updates_equal_inline_and_plain_costmap_updates_to_the_bit() -> None:
    rng = np.random.default_rng(11)
    threaded = CostmapUpdater(CostmapParams())
    inline = CostmapUpdater(CostmapParams(update_thread=False))
    plain = Costmap(CostmapParams())
    assert threaded.threaded and not inline.threaded
    pose = np.zeros(3)
    for k in range(80):
        pose = pose + np.array([0.03, 0.01, 0.02]) + rng.normal(0.0, 0.01, 3)
        scans = [(_random_scan(rng), pose + np.array([0.3, 0.0, 0.0]))]
        if k % 3 == 0:  # now and then a rear LIDAR too (all clear, then all mark)
            scans.append((_random_scan(rng), pose + np.array([-0.3, 0.0, np.pi])))
        for updater in (threaded, inline):
            updater.submit(scans, pose)
            assert updater.collect()
        plain.update_from_scans(scans, pose)
        assert _state(threaded.costmap) == _state(plain)
        assert _state(inline.costmap) == _state(plain)
    assert np.count_nonzero(plain.costs == 254) > 0  # the scans did mark
    threaded.close()


def test_a_scans_map_is_published_at_the_next_collect_not_before() -> None:
    pose = np.zeros(3)
    ranges = np.full(1081, np.inf, dtype=np.float32)
    ranges[540] = 1.0  # one return straight ahead
    updater = CostmapUpdater(CostmapParams())
    updater.submit([(_scan(np.full(1081, np.inf, dtype=np.float32)), pose)], pose)
    updater.collect()
    updater.submit([(_scan(ranges), pose)], pose)
    time.sleep(0.05)  # the thread is done by now: still nothing published
    assert updater.pending
    assert np.count_nonzero(updater.costmap.costs) == 0
    assert updater.collect() and not updater.pending
    assert np.count_nonzero(updater.costmap.costs == 254) == 1
    assert not updater.collect()  # nothing new
    updater.close()


def test_latency_zero_publishes_in_the_same_call() -> None:
    pose = np.zeros(3)
    ranges = np.full(1081, np.inf, dtype=np.float32)
    ranges[540] = 1.0
    updater = CostmapUpdater(CostmapParams(map_latency_cycles=0))
    assert not updater.threaded
    updater.submit([(_scan(ranges), pose)], pose)
    assert not updater.pending
    assert np.count_nonzero(updater.costmap.costs == 254) == 1


def test_reset_drops_a_running_update_and_starts_from_an_empty_map() -> None:
    rng = np.random.default_rng(5)
    updater = CostmapUpdater(CostmapParams())
    pose = np.array([0.4, -0.2, 0.3])
    updater.submit([(_random_scan(rng), pose)], pose)
    updater.collect()
    assert np.count_nonzero(updater.costmap.costs) > 0
    updater.submit([(_random_scan(rng), pose)], pose)
    updater.reset()
    assert not updater.pending
    assert np.count_nonzero(updater.costmap.costs) == 0
    assert tuple(updater.costmap.origin_m) == (0.0, 0.0)
    # and the next updates are those of a new costmap
    plain = Costmap(CostmapParams())
    scans = [(_random_scan(rng), pose)]
    updater.submit(scans, pose)
    updater.collect()
    plain.update_from_scans(scans, pose)
    assert _state(updater.costmap) == _state(plain)
    updater.close()


def test_close_and_garbage_collection_end_the_thread() -> None:
    rng = np.random.default_rng(2)
    before = set(_threads())
    updater = CostmapUpdater(CostmapParams())
    updater.submit([(_random_scan(rng), np.zeros(3))], np.zeros(3))
    (first,) = set(_threads()) - before
    updater.close()  # collects the pending update, then stops
    assert not updater.pending
    assert not first.is_alive()
    updater.submit([(_random_scan(rng), np.zeros(3))], np.zeros(3))  # a later update restarts it
    (second,) = set(_threads()) - before - {first}
    assert second.is_alive()
    del updater
    gc.collect()
    second.join(timeout=5.0)
    assert not second.is_alive()


def test_a_larger_scan_gets_larger_buffers_with_the_same_numbers() -> None:
    rng = np.random.default_rng(8)
    threaded = CostmapUpdater(CostmapParams())
    plain = Costmap(CostmapParams())
    pose = np.zeros(3)
    threads = []
    for n, inc in ((1081, _INCREMENT), (3000, 4.71238898 / 3000), (500, 4.71238898 / 500)):
        for _ in range(3):
            scans = [(_scan(rng.uniform(0.2, 3.0, n).astype(np.float32), increment=inc), pose)]
            threaded.submit(scans, pose)
            threaded.collect()
            plain.update_from_scans(scans, pose)
            assert _state(threaded.costmap) == _state(plain)
        threads.append(threaded._thread)
    # 3000 beams did not fit the first thread's buffers: a second one took over, and kept 500
    assert threads[0] is not threads[1] and threads[1] is threads[2]
    threaded.close()


def test_a_dead_update_thread_is_an_error_not_a_hang() -> None:
    rng = np.random.default_rng(1)
    updater = CostmapUpdater(CostmapParams())
    updater.submit([(_random_scan(rng), np.zeros(3))], np.zeros(3))
    updater.collect()
    thread = updater._thread
    assert thread is not None
    thread.stop()  # the thread ends as if it had crashed; the updater still holds it
    updater.submit([(_random_scan(rng), np.zeros(3))], np.zeros(3))
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="costmap update thread ended"):
        updater.collect()
    assert time.monotonic() - t0 < 2.0


def test_a_collect_after_an_interrupted_one_publishes_instead_of_sleeping_forever() -> None:
    """A Ctrl-C between the wait taking the thread's ``done`` token and ``collect`` marking the
    update collected left it pending with no token to come: the run's close then waited forever
    (found by tests/report/test_report_atomic.py's interrupted run hanging in a full suite run).
    The thread counts the jobs it finished; a wait whose token is gone returns on that count."""
    rng = np.random.default_rng(5)
    updater = CostmapUpdater(CostmapParams())
    plain = Costmap(CostmapParams())
    pose = np.zeros(3)
    scans = [(_random_scan(rng), pose)]
    updater.submit(scans, pose)
    plain.update_from_scans(scans, pose)
    assert updater._thread is not None
    updater._thread.wait()  # the token taken, as by the interrupted collect; still pending
    assert updater.pending
    done = threading.Event()
    waiter = threading.Thread(target=lambda: (updater.collect(), done.set()), daemon=True)
    waiter.start()
    assert done.wait(10.0), "collect slept forever on a token already taken"
    assert _state(updater.costmap) == _state(plain)
    for k in range(20):  # no token is left over: each collect still waits for its own update
        pose = pose + np.array([0.05, 0.0, 0.01])
        scans = [(_random_scan(rng), pose)]
        updater.submit(scans, pose)
        plain.update_from_scans(scans, pose)
        assert updater.collect()
        assert _state(updater.costmap) == _state(plain), k
    updater.close()


@pytest.mark.parametrize("value", [2, -1, True, "1"])
def test_map_latency_cycles_must_be_0_or_1(value: object) -> None:
    with pytest.raises(ParameterError, match=r"map_latency_cycles.*must be 0 or 1"):
        CostmapParams(map_latency_cycles=value)  # type: ignore[arg-type]


def test_update_thread_must_be_a_bool() -> None:
    with pytest.raises(ParameterError, match="update_thread"):
        CostmapParams(update_thread="yes")  # type: ignore[arg-type]


def test_without_posix_semaphores_updates_run_inline_with_the_same_maps(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import loadshare.costmap.updater as cu

    rng = np.random.default_rng(4)
    threaded = CostmapUpdater(CostmapParams())
    monkeypatch.setattr(cu, "_LIBC", None)  # as on macOS (no sem_init)
    fallback = CostmapUpdater(CostmapParams())
    assert threaded.threaded and not fallback.threaded
    pose = np.zeros(3)
    for _ in range(10):
        pose = pose + rng.normal(0.0, 0.05, 3)
        scans = [(_random_scan(rng), pose)]
        for updater in (threaded, fallback):
            updater.submit(scans, pose)
            assert updater.pending  # still one cycle late
            updater.collect()
        assert _state(threaded.costmap) == _state(fallback.costmap)
    threaded.close()
