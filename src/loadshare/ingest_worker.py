"""One background thread that runs one job at a time, and a wait for it to be done.

``obstacle.scan_ingest = worker`` (issue 16) runs a cycle's scan ingest here, after the commands
went out, while the caller goes on (a ROS node publishes and sleeps, a simulator steps its
physics). The compiled kernels of the ingest release the GIL (``nogil=True``), so on a second core
they run beside the caller. Whoever reads what the job writes waits for it first
(:meth:`IngestWorker.wait`): the controller does so at the start of the next step and before
anything that reads or forgets its obstacles, so the results are those of ``after_commands``.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable

_STOP = None  # the job that ends the thread


class IngestWorker:
    """A daemon thread that runs the submitted jobs in order, one at a time.

    A job must not raise (the controller's ingest turns its failures into a fault of the next
    cycle); should one raise anyway, the exception is kept and raised by the next :meth:`wait`.
    """

    def __init__(self, name: str = "loadshare-scan-ingest") -> None:
        self._jobs: queue.SimpleQueue[Callable[[], None] | None] = queue.SimpleQueue()
        self._done = threading.Condition()
        self._pending = 0  # submitted and not done (under _done)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: Callable[[], None]) -> None:
        """Run ``job`` in the thread; :meth:`wait` returns once it (and every earlier job) is done."""
        with self._done:
            self._pending += 1
        self._jobs.put(job)

    @property
    def busy(self) -> bool:
        """A submitted job is not done yet."""
        with self._done:
            return self._pending > 0

    def wait(self) -> None:
        """Return when every submitted job is done (at once when none is pending)."""
        with self._done:
            while self._pending > 0:
                self._done.wait()
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def close(self, timeout_s: float = 5.0) -> None:
        """Finish the pending jobs, then end the thread."""
        self._jobs.put(_STOP)
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            job = self._jobs.get()
            if job is _STOP:
                return
            try:
                job()
            except BaseException as exc:  # kept for wait(): a job's failure is never lost
                self._error = exc
            finally:
                job = None  # (a bound method keeps its object alive: not past its run)
                with self._done:
                    self._pending -= 1
                    if self._pending == 0:
                        self._done.notify_all()
