"""A study's results as tidy pandas tables, saved as Parquet and CSV (SI units, times in s).

=================  =============================================================================
table              one row per
=================  =============================================================================
``summary``        scheme x sweep point: minimum headway, TPH, Appendix C TPH, safety margins
``sweep``          simulated headway of a search: worst run time and delay, passed (a scan: the
                   best offset of each headway)
``scan``           (only for ``[sweep] search = "scan"``) simulated headway x offset: passed,
                   worst delay, ``stage`` scan or refine -- the whole pass/fail pattern
``runs``           run: its key (the run folder), purpose, headway, seed, status, wall time,
                   offset
``passages``       train x station of every run: arrive, depart (or through) times
``run_times``      train of every run: scheduled departure to last station
``approaches``     MA approach of every run: the smallest margin under the true adhesion
``trajectories``   train x step of the report runs (the minimum headway of each scheme)
``train_delays``   (only for a given timetable) train x stop x event (arrival, departure) of
                   its run per scheme: scheduled and actual time, delay (capacity.run.delays)
=================  =============================================================================

``summary``, ``sweep`` and ``scan`` carry the sweep point's axis values as columns and its label
(``point``); the per-run tables carry ``run`` (the run's key), ``point``, ``scheme``,
``purpose`` and ``headway_s``.  ``capacity results OUT`` reads ``summary.parquet`` back.

Every table's rows are sorted by a stated key (``SORT_KEYS``; docs/reference/outputs.md), never
in the order runs finished, so a fresh, a resumed, a ``--jobs 1`` and a ``--jobs 2`` run of a
study write the same bytes, but for the invocation's own columns (``INVOCATION_COLUMNS``).
Sweep points and schemes sort in the study's order, purposes in ``PURPOSES``' order and train
names naturally (``up.2`` before ``up.10``).  Files are written atomically and readable by
others: the mode the umask gives a new file (0644 under umask 022), never mkstemp's 0600.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Final

import pandas as pd
from pyarrow import ArrowException

from capacity.run.delays import SORT_KEY, delay_frame
from capacity.run.engine import StudyResult
from capacity.run.records import RunRecords
from capacity.run.tables import scan_frame, summary_frame, sweep_frame
from capacity.study.axes import SweepPoint

#: A run's purposes in the order of a task (capacity.run.engine.RunLog.purpose).
PURPOSES: Final = ("unimpeded", "search", "timetable", "report")
#: The runs table's order, which the per-run tables follow (their ``run`` is its ``key``).
RUN_ORDER: Final = ("point", "scheme", "purpose", "headway_s", "offset_s", "key")
#: Within one run, each per-run table's rows sorted by these columns.
WITHIN_RUN: Final[Mapping[str, tuple[str, ...]]] = {
    "passages": ("direction", "train", "station_index"),
    "run_times": ("direction", "scheduled_depart_s", "train"),
    "approaches": ("direction", "train", "start_s"),
    "trajectories": ("direction", "train", "time_s"),
}
#: Each table of ``tables`` sorted by these columns (per-run tables: the runs' order first).
SORT_KEYS: Final[Mapping[str, tuple[str, ...]]] = {
    "summary": ("point", "scheme"),
    "sweep": ("point", "scheme", "headway_s"),
    "scan": ("point", "scheme", "headway_s", "offset_s"),
    "runs": RUN_ORDER,
    **{name: ("run", *within) for name, within in WITHIN_RUN.items()},
    "train_delays": ("point", "scheme", *SORT_KEY),
}
#: Columns that tell of the invocation, not the study: they differ between a fresh and a
#: resumed run (``status`` ran / cached; failed stays failed) and with the machine's load.
INVOCATION_COLUMNS: Final[Mapping[str, tuple[str, ...]]] = {"runs": ("status", "wall_s")}


def _point_columns(point: SweepPoint) -> dict[str, object]:
    return {"point": point.label, **point.key}


def summary_table(result: StudyResult) -> pd.DataFrame:
    """One row per scheme and sweep point."""
    frames = []
    for point in result.points:
        schemes = [r for p, r in result.results if p is point]
        frame = summary_frame(schemes)
        frames.append(frame.assign(**_point_columns(point)))
    return pd.concat(frames, ignore_index=True)


def sweep_table(result: StudyResult) -> pd.DataFrame:
    frames = [sweep_frame([r]).assign(**_point_columns(p)) for p, r in result.results]
    return pd.concat(frames, ignore_index=True)


def scan_table(result: StudyResult) -> pd.DataFrame:
    frames = [scan_frame([r]).assign(**_point_columns(p)) for p, r in result.results]
    return pd.concat(frames, ignore_index=True)


def runs_table(result: StudyResult) -> pd.DataFrame:
    """One row per run, in ``RUN_ORDER``."""
    frame = pd.DataFrame([asdict(r) for r in result.runs])
    return sort_table(frame, RUN_ORDER, study_order(result))


def study_order(result: StudyResult) -> dict[str, dict[str, int]]:
    """The rank of each sweep point and scheme label in the study, and of each purpose."""
    return {"point": {p.label: i for i, p in enumerate(result.points)},
            "scheme": {s: i for i, s in enumerate(dict.fromkeys(
                r.plan.label for _, r in result.results))},
            "purpose": {p: i for i, p in enumerate(PURPOSES)}}


def sort_table(frame: pd.DataFrame, by: Sequence[str],
               ranks: Mapping[str, Mapping[str, int]]) -> pd.DataFrame:
    """``frame`` sorted (stable) by the columns of ``by`` it has: a column of ``ranks`` by its
    rank (unknown labels last), ``train`` naturally, other columns by value (NaN last)."""
    columns = [c for c in by if c in frame.columns]
    if not columns:
        return frame.reset_index(drop=True)
    return frame.sort_values(columns, key=lambda c: _sort_column(c, ranks), kind="stable",
                             ignore_index=True)


def _sort_column(column: pd.Series, ranks: Mapping[str, Mapping[str, int]]) -> pd.Series:
    if column.name in ranks:
        rank = ranks[str(column.name)]
        return column.map(lambda v: rank.get(v, len(rank)))
    if column.name == "train":  # digits padded: up.2 before up.10
        return column.astype(str).str.replace(r"\d+", lambda m: m.group().zfill(12),
                                              regex=True)
    return column


def _per_run(result: StudyResult, name: str, frame_of: Callable[[RunRecords], pd.DataFrame],
             keys: set[str] | None = None) -> pd.DataFrame:
    """A records table of every run (or of ``keys``), each row tagged with its run: the runs
    in the runs table's order, each run's rows by ``WITHIN_RUN[name]``."""
    logs = {r.key: r for r in result.runs if r.status != "failed"}
    ranked = runs_table(result)["key"] if logs else ()  # a key once, if two tasks share a run
    order = dict.fromkeys(k for k in ranked if k in result.records)
    frames = []
    for key in order:
        if keys is not None and key not in keys:
            continue
        log = logs[key]
        frame = sort_table(frame_of(result.records[key]), WITHIN_RUN[name], {})
        frames.append(frame.assign(run=key, point=log.point, scheme=log.scheme,
                                   purpose=log.purpose, headway_s=log.headway_s))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def train_delays_table(result: StudyResult) -> pd.DataFrame:
    """Each given train's delays in every scheme's timetable run, by point and scheme, then
    capacity.run.delays.SORT_KEY (empty without a given timetable)."""
    frames = []
    for point, scheme in result.results:
        key = result.report_runs.get((point.label, scheme.plan.label))
        if not point.study.timetable.departures or key not in result.records:
            continue
        lone = [result.records[r.key] for r in result.runs
                if r.purpose == "unimpeded" and r.point == point.label
                and r.scheme == scheme.plan.label and r.key in result.records]
        frame = delay_frame(point.study, result.records[key], lone)
        frames.append(frame.assign(point=point.label, scheme=scheme.plan.label))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def tables(result: StudyResult) -> dict[str, pd.DataFrame]:
    """Every table of the module docstring."""
    report_keys = set(result.report_runs.values())
    scans = {"scan": scan_table(result)} if any(r.scan for _, r in result.results) else {}
    delays = train_delays_table(result)
    given = {"train_delays": delays} if not delays.empty else {}
    ranks = study_order(result)
    frames = {
        "summary": summary_table(result),
        "sweep": sweep_table(result),
        **scans,
        "runs": runs_table(result),
        "passages": _per_run(result, "passages", RunRecords.passage_frame),
        "run_times": _per_run(result, "run_times", RunRecords.run_time_frame),
        "approaches": _per_run(result, "approaches", RunRecords.approach_frame),
        "trajectories": _per_run(result, "trajectories", RunRecords.trajectory_frame,
                                 report_keys),
        **given,
    }
    return {name: frame if name in WITHIN_RUN else sort_table(frame, SORT_KEYS[name], ranks)
            for name, frame in frames.items()}


def write_tables(folder: Path, frames: Mapping[str, pd.DataFrame]) -> None:
    """Each table as ``<name>.parquet`` and ``<name>.csv``, in its rows' order, without the
    pandas index, every file written atomically (``write_atomic``)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, frame in frames.items():
        _write_table(folder, name, frame.reset_index(drop=True))


def _write_table(folder: Path, name: str, frame: pd.DataFrame) -> None:
    write_atomic(folder / f"{name}.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
    write_atomic(folder / f"{name}.csv", lambda tmp: frame.to_csv(tmp, index=False))


def write_atomic(path: Path, write: Callable[[Path], object]) -> Path:
    """``write`` a new temporary file beside ``path``, then rename it onto ``path``.

    ``write`` creates the file itself, so it gets the mode the umask gives (0644 under umask
    022, readable on a shared drive), not the 0600 of ``tempfile.mkstemp``.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


_MESSAGE_CHARS: Final = 120  # of the reader's message in a TableError


class TableError(ValueError):
    """A saved table that cannot be read back as one this tool wrote (one line: the file)."""


def load_table(folder: Path, name: str) -> pd.DataFrame:
    """A saved table (``capacity results``); FileNotFoundError when the study has none,
    TableError when the file is not a Parquet table (truncated, garbage, unreadable)."""
    path = folder / f"{name}.parquet"
    try:
        return pd.read_parquet(path)
    except FileNotFoundError:
        raise
    except (OSError, ValueError, ArrowException) as exc:  # ArrowInvalid is a ValueError too
        first = (str(exc).splitlines() or [type(exc).__name__])[0][:_MESSAGE_CHARS]
        raise TableError(f"{path}: not a table this tool wrote ({first})") from None
