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
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import pandas as pd

from capacity.run.delays import delay_frame
from capacity.run.engine import StudyResult
from capacity.run.records import RunRecords
from capacity.run.tables import scan_frame, summary_frame, sweep_frame
from capacity.study.axes import SweepPoint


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
    return pd.DataFrame([asdict(r) for r in result.runs])


def _per_run(result: StudyResult, frame_of: Callable[[RunRecords], pd.DataFrame],
             keys: set[str] | None = None) -> pd.DataFrame:
    """A records table of every run (or of ``keys``), each row tagged with its run."""
    logs = {r.key: r for r in result.runs if r.status != "failed"}
    frames = []
    for key, records in result.records.items():
        if keys is not None and key not in keys:
            continue
        log = logs[key]
        frames.append(frame_of(records).assign(run=key, point=log.point, scheme=log.scheme,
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
    return {
        "summary": summary_table(result),
        "sweep": sweep_table(result),
        **scans,
        "runs": runs_table(result),
        "passages": _per_run(result, RunRecords.passage_frame),
        "run_times": _per_run(result, RunRecords.run_time_frame),
        "approaches": _per_run(result, RunRecords.approach_frame),
        "trajectories": _per_run(result, RunRecords.trajectory_frame, report_keys),
        **given,
    }


def write_tables(folder: Path, frames: dict[str, pd.DataFrame]) -> None:
    """Each table as ``<name>.parquet`` and ``<name>.csv``, every file written atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, frame in frames.items():
        _atomic(folder / f"{name}.parquet", frame, "parquet")
        _atomic(folder / f"{name}.csv", frame, "csv")


def _atomic(path: Path, frame: pd.DataFrame, kind: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        if kind == "parquet":
            frame.to_parquet(tmp, index=False)
        else:
            frame.to_csv(tmp, index=False)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def load_table(folder: Path, name: str) -> pd.DataFrame:
    """A saved table (``capacity results``); FileNotFoundError when the study has none."""
    return pd.read_parquet(folder / f"{name}.parquet")
