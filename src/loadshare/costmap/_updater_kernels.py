"""Compiled (numba) loop of :mod:`loadshare.costmap.updater`: the map-update thread's whole life.

It calls C functions (POSIX semaphores, ``sched_yield``, ``clock_gettime``) through their addresses
and never takes the GIL (see :mod:`loadshare.costmap.updater`).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from loadshare.costmap._grid_kernels import project_points, update_map

RUN, STOP = 1, 0  # control[0]: keep serving, return
CLOCK_MONOTONIC = 1  # clock_gettime's clock id on Linux


@numba.njit(cache=True, nogil=True)
def serve(wait, trywait, post, sched_yield, clock_gettime,  # type: ignore[no-untyped-def]
          go: int, done: int, control: NDArray[np.int64], clock: NDArray[np.int64],
          clock_address: int,
          layer: NDArray[np.uint8], master: NDArray[np.uint8],
          last_bounds: NDArray[np.float64], ray_seen: NDArray[np.bool_], footprint: NDArray[np.float64],
          queue_costs: NDArray[np.uint8], ranges: NDArray[np.float32],
          cos_sin: NDArray[np.float64], scans: NDArray[np.float64], points: NDArray[np.float64],
          observations: NDArray[np.float64], job_f: NDArray[np.float64],
          job_i: NDArray[np.int64], res: float, raytrace_range_m: float,
          cell_raytrace_range: int, sq_obstacle_range: float, clear_footprint: bool,
          inflation_radius_m: float, cell_inflation_radius: int) -> None:  # pragma: no cover
    """The thread's whole life: wait for ``go`` (polling for ``control[1]`` ns when the last two
    jobs came less than that apart, then sleeping);
    project the job's scans (:func:`project_points`, as
    :meth:`loadshare.costmap.grid.Costmap.project_scan` does) into
    ``points`` and ``observations``; run the update; post ``done``. Returns when ``control[0]``
    is ``STOP``. A wait a signal interrupts is repeated.

    ``scans`` rows (one per scan, ``job_i[3]`` of them): beam count, then the 8 trailing
    arguments of :func:`project_points` (float32 values and the flag, held in double), then the
    laser position x, y [m] in odom; ``ranges[k]`` and ``cos_sin[k]`` hold scan k's beams.
    """
    spin_ns = control[1]
    gap_ns = spin_ns + 1  # between the last two jobs' starts: none yet
    last_start_ns = -1
    while True:
        clock_gettime(np.intc(CLOCK_MONOTONIC), clock_address)
        now_ns = clock[0] * 1_000_000_000 + clock[1]
        # poll only while jobs come faster than the window (a simulation faster than real time)
        spin_until = now_ns + spin_ns if gap_ns <= spin_ns else now_ns
        while trywait(go) != 0:
            clock_gettime(np.intc(CLOCK_MONOTONIC), clock_address)
            if clock[0] * 1_000_000_000 + clock[1] < spin_until:
                sched_yield()
            else:
                while wait(go) != 0:
                    pass
                break
        if control[0] == STOP:
            return
        clock_gettime(np.intc(CLOCK_MONOTONIC), clock_address)
        now_ns = clock[0] * 1_000_000_000 + clock[1]
        if last_start_ns >= 0:
            gap_ns = now_ns - last_start_ns
        last_start_ns = now_ns
        start = 0
        for k in range(job_i[3]):
            n = int(scans[k, 0])
            pts = project_points(ranges[k, :n], cos_sin[k, :n], np.float32(scans[k, 1]),
                                 np.float32(scans[k, 2]), scans[k, 3] != 0.0,
                                 np.float32(scans[k, 4]), np.float32(scans[k, 5]),
                                 np.float32(scans[k, 6]), np.float32(scans[k, 7]),
                                 np.float32(scans[k, 8]))
            m = pts.shape[0]
            for i in range(m):
                points[start + i, 0] = pts[i, 0]
                points[start + i, 1] = pts[i, 1]
            observations[k, 0] = start
            observations[k, 1] = start + m
            observations[k, 2] = scans[k, 9]
            observations[k, 3] = scans[k, 10]
            observations[k, 4] = 1.0  # a scan clears and marks
            observations[k, 5] = 1.0
            start += m
        update_map(layer, master, last_bounds, ray_seen, footprint, queue_costs, points,
                   observations, job_f, job_i, res, raytrace_range_m, cell_raytrace_range,
                   sq_obstacle_range, clear_footprint, inflation_radius_m, cell_inflation_radius)
        post(done)
        control[2] += 1  # jobs done, after the post: a waiter that lost the token reads this
