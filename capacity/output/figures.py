"""Figures: the one home of the matplotlib set-up, chart paths, and atomic chart files.

Every chart of the tool -- the study charts (capacity.output) and the calculators' ``--plot``
(capacity.apps) -- is made by :func:`new_figure` and written by :func:`write_figure`, so the
off-screen backend is chosen here only, whichever module is imported first.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Final

import matplotlib

matplotlib.use("Agg")  # off-screen: no display needed
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

CHART_FORMATS: Final = ("png", "svg", "pdf")
DPI: Final = 150  # readable in print
#: No creation date in a chart file, and SVG ids from a fixed salt: the same chart, the same
#: bytes, whenever it is written (a PNG holds no date).
_NO_DATE: Final = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}
_SVG_SALT: Final = "railway-capacity"


def new_figure(*args: Any, **kwargs: Any) -> tuple[Figure, Any]:
    """A figure and its axes (``matplotlib.pyplot.subplots``'s arguments), drawn off-screen."""
    return plt.subplots(*args, **kwargs)


def discard_figure(fig: Figure) -> None:
    """Free a figure that will not be written (a drawing failed)."""
    plt.close(fig)


def check_chart_path(path: Path) -> None:
    """ValueError unless path names a .png/.svg/.pdf file in an existing folder."""
    if path.suffix.lower().removeprefix(".") not in CHART_FORMATS:
        raise ValueError(f"unknown image format {path.suffix!r}; use "
                         + ", ".join(f".{f}" for f in CHART_FORMATS))
    if path.is_dir():
        raise ValueError(f"{path} is a folder")
    if not path.parent.is_dir():
        raise ValueError(f"folder {path.parent} does not exist")


def write_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) atomically, then close it: a temporary
    file in the same folder, which savefig creates with the umask's mode (0644 under umask
    022), then a rename.  The file holds no date, so the same chart gives the same bytes."""
    try:
        check_chart_path(path)
        kind = path.suffix.lower().removeprefix(".")
        tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
        try:
            with matplotlib.rc_context({"svg.hashsalt": _SVG_SALT}):
                fig.savefig(tmp, format=kind, dpi=DPI, metadata=_NO_DATE.get(kind))
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    finally:
        plt.close(fig)
    return path
