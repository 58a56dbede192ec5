"""Where runs execute: local worker processes or a Dask distributed cluster.

The simulation itself is passed in (``Simulate``: a picklable function from a run's spec to
its records): this package never imports ``traci_control``; the ``capacity`` command
(``capacity_cli``) hands in ``traci_control.worker.simulate``, which loads libsumo in the worker
only.  libsumo runs one simulation per process (docs/models/sumo.md), so every run needs a
process of its own: locally a spawned ``ProcessPoolExecutor`` (``jobs`` workers), on a cluster
the Dask workers (start them with one thread each: ``dask worker ADDRESS --nthreads 1``; a
worker with more threads would run two simulations in one process).  Both hand back
``concurrent.futures.Future`` objects, so the sweep engine waits on either the same way.

Dask was chosen (over hand-written sockets or job arrays) because a ``LocalCluster`` and a real
cluster are driven by the same client code, which the tests exercise end to end.

Stopping: ``abort`` (an interrupted or failed sweep, capacity.apps.study_run) ends the runs
under way.  Locally it sends every worker SIGTERM (each unwinds its run and exits,
capacity.run.worker_guard), gives them ``STOP_GRACE_S`` seconds, kills what is left and
joins the pool, so the parent leaves no process behind; a worker whose parent dies without
stopping it (``kill -9``) ends itself (capacity.run.worker_guard).
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing.connection import wait
from typing import Any, Final, Protocol

from capacity.run.records import RunRecords
from capacity.run.spec import RunSpec
from capacity.run.worker_guard import init_worker, run_guarded

#: how long aborted workers get to unwind their runs before they are killed
STOP_GRACE_S: Final = 5.0

#: One run, in a worker process: a module-level function, so that it pickles by name.
Simulate = Callable[[RunSpec], RunRecords]


class Executor(Protocol):
    """Runs simulations somewhere and hands back futures of their records."""

    def submit(self, spec: RunSpec) -> Future[RunRecords]: ...

    def shutdown(self) -> None:
        """Wait for the runs under way, then release the workers."""
        ...

    def abort(self) -> None:
        """Stop the runs under way and release the workers now."""
        ...


class LocalExecutor:
    """``jobs`` spawned worker processes on this machine."""

    def __init__(self, jobs: int, simulate: Simulate) -> None:
        context = multiprocessing.get_context("spawn")
        self._pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                         initializer=init_worker, initargs=(os.getpid(),))
        self._simulate = simulate

    def submit(self, spec: RunSpec) -> Future[RunRecords]:
        return self._pool.submit(run_guarded, self._simulate, spec)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """SIGTERM to every worker, SIGKILL to those still alive after ``STOP_GRACE_S``,
        then the pool's own shutdown (it finds its workers gone and fails their futures)."""
        # the pool keeps no public list of its processes before Python 3.14's terminate_workers
        workers = list((getattr(self._pool, "_processes", None) or {}).values())
        for worker in workers:
            worker.terminate()
        _wait_all([w.sentinel for w in workers], STOP_GRACE_S)
        for worker in workers:
            if worker.is_alive():
                worker.kill()
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """A Dask distributed scheduler (an address, or a Cluster object in the tests)."""

    def __init__(self, scheduler: Any, simulate: Simulate) -> None:
        from distributed import Client

        self._client = Client(scheduler)
        self._simulate = simulate

    def submit(self, spec: RunSpec) -> Future[RunRecords]:
        done: Future[RunRecords] = Future()
        remote = self._client.submit(self._simulate, spec, pure=False)
        remote.add_done_callback(lambda f: _settle(done, f))
        return done

    def shutdown(self) -> None:
        self._client.close()

    def abort(self) -> None:
        """Closing the client releases its runs (a task already running on a worker ends
        there: Dask cannot stop a running task)."""
        self._client.close()


def _wait_all(sentinels: list[int], timeout_s: float) -> None:
    """Until every process of ``sentinels`` has ended, or ``timeout_s`` (``wait`` itself
    returns at the first one)."""
    deadline = time.monotonic() + timeout_s
    while sentinels and (left_s := deadline - time.monotonic()) > 0:
        ready = wait(sentinels, timeout=left_s)
        sentinels = [s for s in sentinels if s not in ready]


def _settle(done: Future[RunRecords], remote: Any) -> None:
    """Copy a Dask future's outcome into a concurrent.futures one."""
    try:
        done.set_result(remote.result())
    except BaseException as exc:  # the run's own error, re-raised where it is awaited
        done.set_exception(exc)
