"""The sweep engine: sweep points x schemes x seeds -> independent runs -> scheme results.

Every (sweep point, scheme) pair is a *task*: an unimpeded run (one train per direction; one such
run per train type of a mix, each train being judged against a lone train of its type), the headway
search of capacity.analysis.headway, or the scan of headways x offsets of
capacity.analysis.scan (``[sweep] search``; its runs decided as results arrive), and, when
asked, one *report run* at the minimum headway (and its best offset) that records trajectories
for the charts.  All tasks advance
together; every run goes through the run store (capacity.run.store), so a finished run is never
simulated twice, and through an executor (capacity.run.executors: local processes or Dask).

A run that fails (a safety violation, SUMO dying) is kept with its parameters and log; its
task's search counts it as a failing headway, the other runs go on, and the result says how
many runs failed.  Runs are deterministic (seeded), so a resumed, local or Dask execution of
the same study gives the same results.
"""

from __future__ import annotations

import dataclasses
import math
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field

import pandas as pd
from tqdm import tqdm

from capacity.analysis.headway import HeadwaySearch, Probe, Search, Trial, judge
from capacity.analysis.scan import ScanSearch
from capacity.run.delays import delay_frame, most_delayed, timetable_probe
from capacity.run.executors import Executor
from capacity.run.plans import lone_run_groups, run_spec
from capacity.run.records import RunRecords
from capacity.run.spec import RunSpec, SchemePlan
from capacity.run.store import RunStore, run_key
from capacity.run.sweep import SafetyTally, SchemeResult, analytic_tph, plans_of, separation_m
from capacity.study.axes import SweepPoint, sweep_points
from capacity.study.schema import Study

Progress = Callable[[str], None]


@dataclass(frozen=True, slots=True)
class RunLog:
    """One run of the study, as the runs table lists it."""

    key: str
    point: str
    scheme: str
    purpose: str  # "unimpeded" | "search" | "report" | "timetable" (a given one)
    headway_s: float
    seed: int
    status: str  # "ran" | "cached" | "failed"
    wall_s: float
    steps: int
    error: str = ""
    offset_s: float = 0.0  # the scan's offset of the directions after the first


@dataclass(frozen=True, slots=True)
class StudyResult:
    """Everything a study produced: results per task, the runs and their records."""

    points: tuple[SweepPoint, ...]
    results: tuple[tuple[SweepPoint, SchemeResult], ...]
    runs: tuple[RunLog, ...]
    records: dict[str, RunRecords]  # by run key
    report_runs: dict[tuple[str, str], str]  # (point label, scheme) -> run key

    @property
    def failed(self) -> int:
        return sum(1 for r in self.runs if r.status == "failed")


@dataclass(slots=True)
class _Task:
    point: SweepPoint
    plan: SchemePlan
    search: Search
    unimpeded_s: dict[str, float] | None = None  # by "direction|stock", once all are in
    lone_runs: dict[str, float] = field(default_factory=dict)
    n_types: int = 1  # train types of the mix: one unimpeded run each
    n_references: int = 1  # distinct train names among them (one reference run time each)
    given: bool = False  # a given timetable: one run of it instead of the headway search
    timetable_probe: Probe | None = None
    lone_records: list[RunRecords] = field(default_factory=list)  # its unimpeded runs'
    most_delayed: str = ""  # a given timetable: its most delayed train (capacity.run.delays)
    safety: SafetyTally = field(default_factory=SafetyTally)
    failures: int = 0
    report_key: str | None = None
    report_wanted: bool = False
    dead: bool = False  # its unimpeded run failed: nothing to compare a headway with
    busy: set[Trial] = field(default_factory=set)
    bottlenecks: dict[Trial, str] = field(default_factory=dict)  # RunRecords.bottleneck
    fleets: dict[Trial, int] = field(default_factory=dict)  # RunRecords.fleet_size

    @property
    def name(self) -> str:
        return f"{self.point.label} {self.plan.label}".strip()


@dataclass(slots=True)
class _Pending:
    task: _Task
    purpose: str
    headway_s: float
    spec: RunSpec
    key: str
    started_s: float
    offset_s: float = 0.0


class Engine:
    """Runs a study's tasks through a store and an executor, with a progress bar."""

    def __init__(self, store: RunStore, executor: Executor, versions: str, force: bool = False,
                 progress: Progress = tqdm.write, report_runs: bool = True) -> None:
        self._store, self._executor, self._versions = store, executor, versions
        self._force, self._progress, self._report_runs = force, progress, report_runs
        self._running: dict[Future[RunRecords], _Pending] = {}
        self._runs: list[RunLog] = []
        self._records: dict[str, RunRecords] = {}
        # disable=None: the bar shows on a terminal and stays out of logs and pipes
        self._bar = tqdm(total=0, unit="run", desc="runs", leave=False, dynamic_ncols=True,
                         disable=None)

    def run(self, study_points: list[SweepPoint]) -> StudyResult:
        tasks = [_Task(p, plan, _search_of(p), n_types=len(p.study.train_types()),
                       n_references=len({s.name for s in p.study.train_types()}),
                       given=bool(p.study.timetable.departures))
                 for p in study_points for plan in plans_of(p.study)]
        for task in tasks:
            self._submit_lone_runs(task)
        try:
            while self._running:
                done, _ = wait(self._running, return_when=FIRST_COMPLETED)
                for future in done:
                    self._finish(self._running.pop(future), future)
                for task in tasks:
                    self._advance(task)
        finally:
            self._bar.close()
        results = tuple((t.point, _result(t)) for t in tasks)
        reports = {(t.point.label, t.plan.label): t.report_key for t in tasks if t.report_key}
        return StudyResult(tuple(study_points), results, tuple(self._runs), self._records,
                           reports)

    def _submit_lone_runs(self, task: _Task) -> None:
        """The unimpeded runs: one train per direction of each type of the mix; where the
        directions share track, one direction at a time (they would meet; a train turning back
        at a terminal runs both ways: plans.lone_run_groups)."""
        study = task.point.study
        for k in range(task.n_types):
            for directions in lone_run_groups(study, task.plan):
                self._submit(task, "unimpeded", study.sweep.coarse_headways_s[-1], 1,
                             train_type=k, directions=directions)

    def _advance(self, task: _Task) -> None:
        """Submit what the task needs next: search headways, then its report run."""
        if task.unimpeded_s is None or task.dead:
            return
        if task.given:
            if not task.report_wanted:
                task.report_wanted = True
                self._submit(task, "timetable", task.point.study.timetable.headway_s,
                             record=True)
            return
        for trial in task.search.trials():
            if trial not in task.busy:
                task.busy.add(trial)
                self._submit(task, "search", trial.headway_s, offset_s=trial.offset_s)
        if (self._report_runs and not task.search.trials() and not task.busy
                and not task.report_wanted and math.isfinite(task.search.min_headway_s)):
            task.report_wanted = True
            self._submit(task, "report", task.search.min_headway_s, record=True,
                         offset_s=task.search.best_offset_s)

    def _submit(self, task: _Task, purpose: str, headway_s: float, n_trains: int | None = None,
                record: bool = False, train_type: int | None = None, offset_s: float = 0.0,
                directions: tuple[str, ...] | None = None) -> None:
        spec = run_spec(task.point.study, task.plan, headway_s, n_trains, offset_s)
        spec = dataclasses.replace(spec, record_trajectories=record)
        if directions is not None:  # a lone run of some directions only
            spec = dataclasses.replace(
                spec, run_id=f"{spec.run_id}, {' '.join(directions)} only",
                timetable=dataclasses.replace(spec.timetable, directions=directions))
        if train_type is not None and spec.train_types:  # a lone train of one type of the mix
            spec = dataclasses.replace(spec, train_types=(spec.train_types[train_type],),
                                       train_sbds=(spec.train_sbds[train_type],))
        key = run_key(spec, self._versions)
        if purpose in ("report", "timetable"):
            task.report_key = key
        future: Future[RunRecords] = Future()
        cached = None if self._force else self._store.load(key)
        if cached is not None:
            future.set_result(cached)
        else:
            future = self._executor.submit(spec)
        self._running[future] = _Pending(task, purpose, headway_s, spec, key,
                                         -1.0 if cached is not None else time.perf_counter(),
                                         offset_s)
        self._bar.total += 1
        self._bar.refresh()

    def _finish(self, pending: _Pending, future: Future[RunRecords]) -> None:
        task, cached = pending.task, pending.started_s < 0
        try:
            records = future.result()
        except Exception as exc:
            self._failed(pending, exc)
            return
        if not cached:
            self._store.save(pending.key, pending.spec, records)
        self._records[pending.key] = records
        self._log(pending, "cached" if cached else "ran", records)
        task.safety.add(records)
        if pending.purpose == "unimpeded" and records.failure:
            task.dead = True
            self._progress(f"  {task.name:<40} unimpeded run fails: {records.failure}")
        elif pending.purpose == "unimpeded":
            task.lone_records.append(records)
            frame = _by_stock(records.run_time_frame())
            task.lone_runs.update(zip(frame["direction"], frame["run_time_s"], strict=True))
            n_directions = len(task.point.study.timetable.directions)
            if len(task.lone_runs) == task.n_references * n_directions:
                task.unimpeded_s = dict(task.lone_runs)
        elif pending.purpose == "search":
            self._record_probe(task, Trial(pending.headway_s, pending.offset_s), records)
        elif pending.purpose == "timetable" and records.failure:
            task.timetable_probe = Probe(math.nan, math.nan, math.inf, False)
        elif pending.purpose == "timetable":
            task.timetable_probe, task.most_delayed = _timetable_verdict(task, records)

    def _record_probe(self, task: _Task, trial: Trial, records: RunRecords) -> None:
        """Judge a search run; one whose timetable could not be run to its end (a deadlock,
        stalled trains: ``RunRecords.failure``) fails its headway."""
        tolerance = task.point.study.sweep.tolerance
        if records.failure:
            probe = Probe(trial.headway_s, math.nan, math.inf, False, trial.offset_s)
        else:
            probe = judge(trial.headway_s, _by_stock(records.run_time_frame()),
                          _unimpeded_s(task), tolerance, trial.offset_s)
        task.search.record(probe)
        task.busy.discard(trial)
        task.bottlenecks[trial] = records.bottleneck
        task.fleets[trial] = records.fleet_size
        verdict = f"fails: {records.failure}" if records.failure else (
            "ok" if probe.passed else "late")
        self._progress(f"  {task.name:<40} headway {trial.headway_s:7.1f} s{_offset(trial)}  "
                  f"worst delay {probe.max_excess:6.1%}  {verdict}")

    def _failed(self, pending: _Pending, exc: BaseException) -> None:
        task = pending.task
        log = "".join(traceback.format_exception(exc))
        folder = self._store.save_failure(pending.key, pending.spec, log)
        task.failures += 1
        self._log(pending, "failed", None, f"{type(exc).__name__}: {exc}")
        trial = Trial(pending.headway_s, pending.offset_s)
        self._progress(f"  {task.name:<40} headway {pending.headway_s:7.1f} s{_offset(trial)}  "
                  f"FAILED ({type(exc).__name__}; log in {folder})")
        if pending.purpose == "search":
            task.search.record(Probe(trial.headway_s, math.nan, math.inf, False, trial.offset_s))
            task.busy.discard(trial)
        elif pending.purpose == "unimpeded":
            task.dead = True

    def _log(self, pending: _Pending, status: str, records: RunRecords | None,
             error: str = "") -> None:
        wall_s = 0.0 if pending.started_s < 0 else time.perf_counter() - pending.started_s
        self._runs.append(RunLog(
            pending.key, pending.task.point.label, pending.task.plan.label, pending.purpose,
            pending.headway_s, pending.spec.seed, status, wall_s,
            records.steps if records is not None else 0, error, pending.offset_s))
        self._bar.update(1)
        running = sum(1 for p in self._running.values() if p.started_s >= 0)
        self._bar.set_postfix(running=running, cached=self._count("cached"),
                              failed=self._count("failed"), refresh=False)

    def _count(self, status: str) -> int:
        return sum(1 for r in self._runs if r.status == status)


def _unimpeded_s(task: _Task) -> dict[str, float]:
    """The task's unimpeded run times: every headway run is judged against them."""
    if task.unimpeded_s is None:
        raise RuntimeError(f"{task.name}: a headway run finished before its unimpeded runs")
    return task.unimpeded_s


def _timetable_verdict(task: _Task, records: RunRecords) -> tuple[Probe, str]:
    """A given timetable's verdict and its most delayed train: trains with a schedule at
    their stops are judged against it, others by their run times against the lone trains'
    (capacity.run.delays)."""
    study = task.point.study
    delays = delay_frame(study, records, task.lone_records)
    if any(d.stops for d in study.timetable.departures):
        probe = timetable_probe(delays, study.sweep.tolerance)
    else:
        probe = judge(math.nan, _by_stock(records.run_time_frame()), _unimpeded_s(task),
                      study.sweep.tolerance)
    return probe, most_delayed(delays)


def _by_stock(run_times: pd.DataFrame) -> pd.DataFrame:
    """Run times keyed "direction|stock": each train is judged against a lone train like it."""
    keyed = run_times.copy()
    keyed["direction"] = keyed["direction"] + "|" + keyed["stock"]
    return keyed


def _offset(trial: Trial) -> str:
    """The progress line's offset, shown only for a run with one."""
    return f" offset {trial.offset_s:6.1f} s" if trial.offset_s else ""


def _search_of(point: SweepPoint) -> Search:
    """The ``[sweep] search``; a scan of one direction has only offset 0 to try (the offset
    shifts the directions after the first)."""
    sweep, timetable = point.study.sweep, point.study.timetable
    if sweep.search == "scan":
        offsets = sweep.offsets if len(timetable.directions) > 1 else (0.0,)
        return ScanSearch(sweep.scan_grid_s(), offsets, sweep.resolution_s)
    return HeadwaySearch(sweep.coarse_headways_s, sweep.resolution_s)


def _result(task: _Task) -> SchemeResult:
    study, search = task.point.study, task.search
    scan, probes = None, search.probe_list
    if isinstance(search, ScanSearch):
        # the run-time chart's points: a scan's best offset at each headway (all in ``scan``)
        scan, probes = search.result(), search.best_probes()
    if task.dead:
        status, min_headway_s = "failed (unimpeded run)", math.nan
    elif task.given:
        probe = task.timetable_probe
        status = "failed (timetable run)" if probe is None else (
            f"timetable {'ok' if probe.passed else 'late'}, worst delay {probe.max_excess:.1%}"
            + (f"; most delayed {task.most_delayed}" if task.most_delayed else ""))
        probes, min_headway_s = ((probe,) if probe else ()), math.nan
    else:
        status, min_headway_s = search.status, search.min_headway_s
    if task.failures:
        status = f"{status}, {task.failures} failed run(s)"
    at = _telling(probes, min_headway_s)
    return SchemeResult(task.plan, separation_m(study, task.plan), task.unimpeded_s or {},
                        probes, min_headway_s, status, analytic_tph(study, task.plan),
                        task.safety, None if task.given or task.dead else scan,
                        task.bottlenecks.get(at, "") if at else "",
                        len(study.timetable.directions), task.fleets.get(at, 0) if at else 0)


def _telling(probes: Sequence[Probe], min_headway_s: float) -> Trial | None:
    """The run whose bottleneck and fleet the summary gives: the one at the minimum headway
    (with none: at the longest headway tried, the run closest to working)."""
    at = [p.trial for p in probes if p.passed and p.headway_s == min_headway_s]
    if not at and probes:
        at = [max(probes, key=lambda p: p.headway_s).trial]
    return at[0] if at else None


def run_study(study: Study, engine: Engine) -> StudyResult:
    """Every task of every sweep point of the study (see the module docstring)."""
    return engine.run(sweep_points(study))
