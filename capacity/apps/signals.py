"""SIGTERM stops ``capacity run`` as Ctrl-C does: the workers stopped, finished runs kept.

Inside :func:`stop_on_signals` SIGINT raises ``KeyboardInterrupt`` (as Python's own handler
does) and SIGTERM raises :class:`Terminated`, a kind of ``KeyboardInterrupt``, in the main
thread; the sweep aborts its executor on the way out (capacity.apps.study_run.run) and the
command line turns them into exit codes 130 and 143 (128 + the signal).  Once one of them has
been raised the process is on its way out: on leaving, both signals are ignored for the rest
of it, so a repeated Ctrl-C cannot interrupt the interpreter's own exit with a traceback.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Final

#: exit codes of a stopped ``capacity run``: 128 + the signal, as a shell reports it
EXIT_SIGINT: Final = 128 + signal.SIGINT
EXIT_SIGTERM: Final = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is, like Ctrl-C's KeyboardInterrupt."""


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise in the main thread while inside; nothing is installed when
    called from another thread (Python delivers signals to the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, _raise)
    signal.signal(signal.SIGTERM, _raise)
    stopped = False
    try:
        yield
    except KeyboardInterrupt:
        stopped = True
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if stopped else handler)


def _raise(signum: int, frame: FrameType | None) -> None:
    if signum == signal.SIGTERM:
        raise Terminated
    raise KeyboardInterrupt
