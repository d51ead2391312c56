"""The costmap's map-update thread: each scan's update runs beside the control cycle.

On the robot, costmap_2d updates its layered costmap in a thread of its own
(``update_frequency``, 60 Hz in the thesis' Table 6.2) and the controller reads the last map that
thread finished, so the map lags the scan by up to a period of that thread. loadshare fixes the lag
at exactly one control period (``CostmapParams.map_latency_cycles = 1``, the default): the update
of a scan starts in the control cycle the scan arrives and its map is read from the next cycle on.
Because the controller waits for the update before it reads the map, the lag does not depend on
when the thread runs: a run gives the same numbers, to the bit, with the update in the thread
(``CostmapParams.update_thread``, default true) or inline. ``map_latency_cycles = 0`` is the
synchronous map: updated and read in the same cycle (no overlap, the thread is not used).

Two costmaps: the *live* one, which the update writes, and the *published* one
(:attr:`CostmapUpdater.costmap`), a copy taken when an update is collected. The controller (and a
ROS node publishing the map) read only the published one; nobody reads the live one while an
update runs.

The thread never holds the GIL: it runs one compiled loop
(:func:`loadshare.costmap._updater_kernels.serve`) that waits on a POSIX semaphore, runs
:func:`loadshare.costmap._grid_kernels.update_map` on the live costmap's arrays and posts a
second semaphore. A Python thread would take the GIL on every wake-up and stall the
control cycle each time (measured: slower than no thread at all on this 2-core machine). Where
POSIX semaphores are missing (macOS has no ``sem_init``), or numba cannot call C functions through
their addresses, the update runs inline, with the same numbers (``CostmapUpdater.threaded``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading
import time
import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

from loadshare.costmap._updater_kernels import RUN, STOP, serve
from loadshare.costmap.grid import Costmap, ScanProjection, UpdateJob
from loadshare.io_types import ScanInput
from loadshare.params import CostmapParams

_SEM_BYTES = 64  # glibc's sem_t is 32 bytes on 64-bit Linux; room to spare
_WAIT_SLICE_S = 0.1  # [s] how often a waiting controller checks that the thread is alive
_WAIT_SPIN_S = 0.002  # [s] how long a waiting controller polls before it sleeps
# When updates come less than _SPIN_NS apart (a simulation faster than real time), the thread
# keeps polling for the next one for _SPIN_NS after each, yielding the core to any other runnable
# thread between polls, before it sleeps on the semaphore: waking a sleeping thread costs the
# poster (the control cycle) 20–60 µs on this machine, measured. On a robot (a scan every 25 ms)
# it does not poll: it sleeps and is woken once per scan.
_SPIN_NS = 3_000_000


class _CFunction(types.WrapperAddressProtocol):
    """A C function that compiled code calls through its address (``int f(intptr)`` by default)."""

    def __init__(self, fn: Any, signature: Any = None) -> None:
        address = ctypes.cast(fn, ctypes.c_void_p).value
        assert address is not None
        self._address = int(address)
        self._signature = signature if signature is not None else types.intc(types.intp)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return self._signature


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _Libc:
    """The libc functions of the update thread: POSIX semaphores, ``sched_yield``,
    ``clock_gettime`` (callable from Python through ctypes, and from compiled code: ``*_c``)."""

    def __init__(self, libc: ctypes.CDLL) -> None:
        self.init = libc.sem_init
        self.init.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint]
        self.init.restype = ctypes.c_int
        self.post = libc.sem_post
        self.trywait = libc.sem_trywait
        self.timedwait = libc.sem_timedwait
        for fn in (self.post, self.trywait):
            fn.argtypes = [ctypes.c_void_p]
            fn.restype = ctypes.c_int
        self.timedwait.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Timespec)]
        self.timedwait.restype = ctypes.c_int
        self.sched_yield = libc.sched_yield
        self.sched_yield.argtypes = []
        self.sched_yield.restype = ctypes.c_int
        self.wait_c = _CFunction(libc.sem_wait)
        self.trywait_c = _CFunction(libc.sem_trywait)
        self.post_c = _CFunction(libc.sem_post)
        self.yield_c = _CFunction(libc.sched_yield, types.intc())
        self.clock_c = _CFunction(libc.clock_gettime, types.intc(types.intc, types.intp))

    @staticmethod
    def load() -> _Libc | None:
        """libc, or None where its semaphores do not work (macOS has no ``sem_init``) or numba
        cannot call C functions through their address (``numba.experimental.function_type``)."""
        try:
            import numba.experimental.function_type  # noqa: F401  (registers typeof of _CFunction)

            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            funcs = _Libc(libc)
            probe = np.zeros(_SEM_BYTES, dtype=np.uint8)
            if funcs.init(probe.ctypes.data, 0, 0) != 0:
                return None
        except (ImportError, OSError, AttributeError):
            return None
        return funcs


_LIBC = _Libc.load()


def _stop_thread(lib: _Libc, semaphores: NDArray[np.uint8], control: NDArray[np.int64],
                 thread: threading.Thread) -> None:
    control[0] = STOP
    lib.post(semaphores.ctypes.data)
    thread.join(timeout=5.0)


class _UpdateThread:
    """One thread running updates of one live costmap, with buffers for the jobs' scans."""

    def __init__(self, live: Costmap, lib: _Libc, n_beams: int, n_scans: int) -> None:
        self._libc = lib
        self._semaphores = np.zeros(2 * _SEM_BYTES, dtype=np.uint8)
        self._go = self._semaphores.ctypes.data
        self._done = self._go + _SEM_BYTES
        if lib.init(self._go, 0, 0) != 0 or lib.init(self._done, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "sem_init failed")
        # command, spin window [ns], jobs done (the thread counts them after posting ``done``)
        self._control = np.array([RUN, _SPIN_NS, 0], dtype=np.int64)
        self._jobs_posted = 0
        self._clock = np.zeros(2, dtype=np.int64)  # struct timespec (tv_sec, tv_nsec)
        self._ranges = np.zeros((n_scans, n_beams), dtype=np.float32)
        self._cos_sin = np.zeros((n_scans, n_beams, 2))
        self._cos_sin_key: list[tuple[int, float, float] | None] = [None] * n_scans
        self._scans = np.zeros((n_scans, 11))
        self._points = np.zeros((n_scans * n_beams, 2))
        self._observations = np.zeros((n_scans, 6))
        self._job_f = np.zeros(6)
        self._job_i = np.zeros(4, dtype=np.int64)
        self.pid = os.getpid()
        self._thread = threading.Thread(
            target=serve,
            args=(lib.wait_c, lib.trywait_c, lib.post_c, lib.yield_c, lib.clock_c, self._go,
                  self._done, self._control, self._clock, self._clock.ctypes.data,
                  *live.kernel_arrays(), self._ranges, self._cos_sin, self._scans, self._points,
                  self._observations, self._job_f, self._job_i, *live.kernel_constants),
            name="loadshare-costmap",
            daemon=True,
        )
        self._thread.start()
        self._finalizer = weakref.finalize(
            self, _stop_thread, lib, self._semaphores, self._control, self._thread
        )

    def fits(self, scans: Sequence[ScanProjection]) -> bool:
        n_scans, n_beams = self._ranges.shape
        return len(scans) <= n_scans and all(sp.ranges.size <= n_beams for sp in scans)

    def start(self, job: UpdateJob, scans: Sequence[ScanProjection]) -> None:
        """Hand the job to the idle thread (its scans must fit) and return at once.

        Args:
            job: the update without observations (window origin, robot pose, reinflate).
            scans: the scans to project, clear and mark with (in this order).
        """
        for k, sp in enumerate(scans):
            n = sp.ranges.size
            self._ranges[k, :n] = sp.ranges
            if self._cos_sin_key[k] != sp.key:  # the scan geometry is fixed: copied once
                self._cos_sin[k, :n] = sp.cos_sin
                self._cos_sin_key[k] = sp.key
            self._scans[k, 0] = n
            self._scans[k, 1:9] = sp.args
            self._scans[k, 9:11] = sp.origin_odom
        self._job_f[:] = job.job_f
        self._job_i[:3] = job.job_i[:3]
        self._job_i[3] = len(scans)
        self._libc.post(self._go)
        self._jobs_posted += 1

    def wait(self) -> None:
        """Until the job started last is done.

        Raises:
            RuntimeError: the thread ended without finishing it (its traceback went to stderr).
        """
        lib = self._libc
        if lib.trywait(self._done) == 0:
            return
        # nearly done, as a rule: poll (yielding the core) before sleeping, whose wake-up costs
        spin_until = time.perf_counter() + _WAIT_SPIN_S
        while time.perf_counter() < spin_until:
            lib.sched_yield()
            if lib.trywait(self._done) == 0:
                return
        while True:
            deadline = time.time() + _WAIT_SLICE_S
            ts = _Timespec(int(deadline), int((deadline % 1.0) * 1e9))
            if lib.timedwait(self._done, ctypes.byref(ts)) == 0:
                return
            if self._control[2] >= self._jobs_posted:
                # Done, and its token already taken: by a wait that an exception (a Ctrl-C)
                # interrupted between taking it and returning, leaving the update pending. Without
                # this the next wait (the run's close) slept forever. A token posted since the
                # last slice is taken here, so none is left over for the next job.
                lib.trywait(self._done)
                return
            if not self._thread.is_alive():
                raise RuntimeError(
                    "costmap update thread ended without finishing the update "
                    "(its error is printed above); set costmap.update_thread: false to update inline"
                )

    def stop(self) -> None:
        self._finalizer()


class CostmapUpdater:
    """The live costmap, its update thread and the published copy the controller reads.

    Args:
        params: the costmap parameters, including ``map_latency_cycles`` and ``update_thread``.
    """

    def __init__(self, params: CostmapParams) -> None:
        self._params = params
        self._live = Costmap(params)
        self._published = Costmap(params)
        self._pending = False
        self._thread: _UpdateThread | None = None
        self._libc = _LIBC
        self._threaded = (
            params.map_latency_cycles > 0 and params.update_thread and self._libc is not None
        )

    @property
    def costmap(self) -> Costmap:
        """The map to read: the one of the last collected update (do not update it)."""
        return self._published

    @property
    def threaded(self) -> bool:
        """Whether updates run in the map-update thread (else inline, with the same numbers)."""
        return self._threaded

    @property
    def pending(self) -> bool:
        """An update was submitted and not yet collected."""
        return self._pending

    def submit(self, scans: Sequence[tuple[ScanInput, ArrayLike]], pose_base_odom: ArrayLike) -> None:
        """Start one update from these scans (front and rear: all clear, then all mark).

        With ``map_latency_cycles = 0`` the update is done and published on return; else it is
        published by the next :meth:`collect`. A pending update is collected first.

        Args:
            scans: (scan, pose_laser_odom) pairs, each pose (3,) [m, m, rad] in odom.
            pose_base_odom: (3,) [m, m, rad] base_link pose in odom.

        Raises:
            InputError: a pose is not 3 finite numbers (nothing changes then).
        """
        self.collect()
        live = self._live
        if self._threaded:
            projections = [live.scan_projection(scan, pose) for scan, pose in scans]
            job = live.prepare_update(pose_base_odom, ())
            self._thread_for(projections).start(job, projections)
        else:
            observations = [live.project_scan(scan, pose) for scan, pose in scans]
            live.apply_update(live.prepare_update(pose_base_odom, observations))
        self._pending = True
        if self._params.map_latency_cycles == 0:
            self.collect()

    def collect(self) -> bool:
        """Publish the pending update (waiting for the thread if it is still running).

        Returns:
            True if a new map was published.

        Raises:
            RuntimeError: the update thread died (the map stays the previous one).
        """
        if not self._pending:
            return False
        if self._threaded:
            assert self._thread is not None
            self._thread.wait()
        self._pending = False
        self._published.copy_state_from(self._live)
        return True

    def reset(self) -> None:
        """Forget the map (both copies); a running update is waited for and dropped."""
        if self._pending and self._threaded:
            assert self._thread is not None
            self._thread.wait()
        self._pending = False
        self._live.clear()
        self._published.clear()

    def close(self) -> None:
        """Stop the update thread (a later update starts a new one)."""
        if self._pending:
            self.collect()
        if self._thread is not None:
            self._thread.stop()
            self._thread = None

    def _thread_for(self, scans: Sequence[ScanProjection]) -> _UpdateThread:
        """The thread, started on first use, after a fork, or with larger buffers when needed."""
        thread = self._thread
        if thread is not None and thread.pid == os.getpid() and thread.fits(scans):
            return thread
        if thread is not None:
            thread.stop()
        assert self._libc is not None
        self._thread = _UpdateThread(
            self._live,
            self._libc,
            max([2048, *(sp.ranges.size for sp in scans)]),
            max(2, len(scans)),
        )
        return self._thread
