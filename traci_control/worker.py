"""The simulation as the tool's executors run it: one run in a worker process.

libsumo is imported on the first call, in the worker, so the process that plans the study and
hands out the runs never loads it (libsumo runs one simulation per process,
docs/models/sumo.md).
"""

from __future__ import annotations

from multiprocessing.reduction import ForkingPickler

from capacity.core.errors import WorkerError
from capacity.run.records import RunRecords
from capacity.run.spec import RunSpec


def simulate(spec: RunSpec) -> RunRecords:
    """One run of ``spec`` (module-level, so that it pickles by name); its error travels back
    to the process that awaits it with its real message (:func:`portable`)."""
    from traci_control.simulation import run

    try:
        return run(spec)
    except Exception as exc:
        travelling = portable(exc)
        if travelling is exc:
            raise
        raise travelling from exc


def portable(exc: Exception) -> Exception:
    """``exc`` itself if it pickles (as the worker pool sends it back: multiprocessing's
    ForkingPickler), else a WorkerError with its type and message (the worker's traceback,
    the original's included, comes along as text)."""
    try:
        ForkingPickler.loads(ForkingPickler.dumps(exc))
    except Exception:
        return WorkerError(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    return exc
