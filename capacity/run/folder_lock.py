"""One ``capacity run`` at a time per output folder: an advisory lock on ``OUT/.lock``.

:func:`locked_folder` holds ``fcntl.flock(LOCK_EX | LOCK_NB)`` on ``OUT/.lock``, which holds
the pid of its holder, for the whole run.  A second run on the same folder is refused at once
(:class:`FolderBusy`, naming the folder and that pid) rather than made to wait: two runs
would simulate the same runs twice, and the user decides whether to wait, stop the other or
choose another folder.  ``capacity results`` only reads, and takes no lock.

The lock is the kernel's: it goes with the process, however it ends, so a ``.lock`` file
left by a killed run blocks nothing.  On a normal exit the file is removed while still
locked; a run that locked a file someone removed meanwhile locks the new one instead (the
inode check in :func:`_lock`).  Where ``fcntl`` does not exist (Windows) there is no lock.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Final

LOCK_NAME: Final = ".lock"


class FolderBusy(Exception):
    """Another process holds the output folder's lock."""

    def __init__(self, folder: Path, holder: str) -> None:
        self.folder, self.holder = folder, holder
        super().__init__(f"{folder} is in use by another capacity run (pid {holder}); wait "
                         "for it to finish, stop it, or give another output folder")


@contextlib.contextmanager
def locked_folder(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock while inside (the folder must exist); FolderBusy if another
    process has it, RuntimeError (one line) if the lock file cannot be made."""
    if sys.platform == "win32":
        yield
        return
    path = folder / LOCK_NAME
    try:
        fd = _lock(path)
    except OSError as exc:
        raise RuntimeError(f"cannot lock {folder}: {exc.strerror or exc}") from None
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


def _lock(path: Path) -> int:
    """The open, locked lock file, our pid written in it."""
    import fcntl

    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderBusy(path.parent, _holder(path)) from None
        except BaseException:
            os.close(fd)
            raise
        if _same_file(fd, path):
            break
        os.close(fd)  # its holder removed it as we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
    except BaseException:
        os.close(fd)
        raise
    return fd


def _same_file(fd: int, path: Path) -> bool:
    try:
        return os.path.samestat(os.fstat(fd), os.stat(path))
    except FileNotFoundError:
        return False


def _holder(path: Path) -> str:
    """The pid written in the lock file, or "unknown" (it may not have been written yet)."""
    try:
        text = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return "unknown"
    return text if text.isdigit() else "unknown"
