"""The project's exceptions: bad input (one line, exit code 2), unsafe runs, failed timetables."""

from __future__ import annotations


class StudyError(Exception):
    """Bad user input: names the file and the field, never shows a traceback."""

    def __init__(self, path: str, field: str, problem: str) -> None:
        self.path = path
        self.field = field
        self.problem = problem
        where = f"{path}: {field}" if field else path
        super().__init__(f"{where}: {problem}")


class SafetyViolation(Exception):
    """A safety invariant failed during a run (collision, MA overrun, overspeed)."""


class OperationalFailure(Exception):
    """A run that cannot go on although nothing unsafe happened (a deadlock, trains stalled):
    its timetable does not work, so its headway fails; not a fault of the tool."""


class WorkerError(RuntimeError):
    """A run's error that could not travel back from its worker process as itself (libsumo's
    exceptions hold SWIG objects, which do not pickle): its type and message, as text."""
