"""A local worker process ends with the process that started it, cleanly.

``LocalExecutor`` (capacity.run.executors) starts every worker with :func:`init_worker` and
runs each simulation through :func:`run_guarded`:

- the worker ignores SIGINT: Ctrl-C on a terminal reaches the whole process group, and it is
  the parent's to handle (it stops the workers itself, ``LocalExecutor.abort``);
- SIGTERM unwinds the run under way (its temporary folder is removed and SUMO closed on the
  way out) and ends the worker with exit code 143 (128 + 15); a second SIGTERM meanwhile is
  ignored, so the unwinding finishes;
- the worker notices its parent's death, even by ``kill -9``, and then stops as on SIGTERM.
  On Linux the kernel tells it: ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` (prctl(2)), called in
  the worker itself, which ``multiprocessing``'s spawn context starts as a direct child of
  the parent.  The signal comes when the *thread* that spawned the worker ends;
  ``ProcessPoolExecutor`` spawns from the thread that calls ``submit``, the main thread of
  the sweep engine, which lives as long as the process.  Elsewhere (no prctl), a daemon
  thread polls ``os.getppid()`` every ``POLL_S`` seconds and sends the worker SIGTERM when
  the parent is gone.  Either way a parent that died before the worker was set up is caught
  by comparing ``os.getppid()`` with the parent's pid.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Final

from capacity.run.records import RunRecords
from capacity.run.spec import RunSpec, run_tmp_prefix

#: option of prctl(2) that sets the signal sent at the parent's death, <linux/prctl.h>
PR_SET_PDEATHSIG: Final = 1
#: how often the fallback watchdog looks for its parent
POLL_S: Final = 1.0
#: a worker's exit code when stopped: 128 + SIGTERM, as a shell reports it
STOPPED_EXIT: Final = 128 + signal.SIGTERM


class WorkerStopped(SystemExit):
    """Raised in a worker by SIGTERM: unwinds the run under way, then ends the worker."""


def init_worker(parent_pid: int) -> None:
    """The initializer of every local worker process (see the module's docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop)
    if not _die_with_parent():
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True,
                         name="parent-watchdog").start()
    if os.getppid() != parent_pid:  # the parent died before the worker could listen
        os._exit(STOPPED_EXIT)


def run_guarded(simulate: Callable[[RunSpec], RunRecords], spec: RunSpec) -> RunRecords:
    """``simulate(spec)``; stopped by SIGTERM, the worker exits once the run has unwound
    (``ProcessPoolExecutor``'s worker loop would take the SystemExit for the run's result
    and wait for the next run)."""
    try:
        return simulate(spec)
    except WorkerStopped:
        _remove_run_folders()
        os._exit(STOPPED_EXIT)


def _remove_run_folders() -> None:
    """What is left of this worker's run folders, even one a signal interrupted between its
    making and its ``with`` block."""
    for folder in Path(tempfile.gettempdir()).glob(f"{run_tmp_prefix()}*"):
        shutil.rmtree(folder, ignore_errors=True)


def _stop(signum: int, frame: FrameType | None) -> None:
    """SIGTERM in a worker: ignore any further one, unwind from where the worker is."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise WorkerStopped(STOPPED_EXIT)


def _die_with_parent() -> bool:
    """Ask Linux for SIGTERM when the parent dies; False where prctl is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return False
    done: int = prctl(ctypes.c_int(PR_SET_PDEATHSIG), ctypes.c_ulong(signal.SIGTERM),
                      ctypes.c_ulong(0), ctypes.c_ulong(0), ctypes.c_ulong(0))
    return done == 0


def _watch_parent(parent_pid: int) -> None:
    """The fallback watchdog: SIGTERM to this worker once its parent is gone."""
    while os.getppid() == parent_pid:
        time.sleep(POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)
