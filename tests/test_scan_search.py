"""The scan search (capacity.analysis.scan) on synthetic pass/fail patterns, its [sweep] keys,
the timetable offset, and the engine driving a scan through a fake executor (no SUMO)."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

import pytest

from capacity.analysis.headway import HeadwaySearch, Probe, Trial
from capacity.analysis.scan import ScanSearch, pattern_text
from capacity.core.errors import StudyError
from capacity.output.figures import discard_figure
from capacity.output.pass_fail_chart import pass_fail_figure
from capacity.run.engine import Engine
from capacity.run.plans import run_spec
from capacity.run.records import RunRecords, RunTime
from capacity.run.results import scan_table, summary_table
from capacity.run.spec import RunSpec, Timetable
from capacity.run.store import RunStore, run_key
from capacity.run.sweep import plans_of
from capacity.study.axes import sweep_points
from capacity.study.load import load_study
from capacity.study.schema import Study
from capacity.study.search import DEFAULT_OFFSETS
from traci_control.simulation import timetable

Verdict = Callable[[float, float], bool]  # (headway s, offset s) -> passes
OFFSETS = DEFAULT_OFFSETS
ONE_SCHEME = '[[schemes]]\ntype = "fixed-block"\n'


def drive(search: ScanSearch | HeadwaySearch, passes: Verdict) -> int:
    """Answer every trial the search asks for; the number of runs it took."""
    runs = 0
    while trials := search.trials():
        for t in trials:
            ok = passes(t.headway_s, t.offset_s)
            search.record(Probe(t.headway_s, 0.0, 0.0 if ok else 0.5, ok, t.offset_s))
            runs += 1
    return runs


def sbahn(headway_s: float, _offset_s: float) -> bool:
    """The S-Bahn net's pattern (plain SUMO): passes at 406-706 s and from 1199 s."""
    return 406.0 <= headway_s <= 706.0 or headway_s >= 1199.0


def grid_s(from_s: float, to_s: float, step_s: float) -> tuple[float, ...]:
    return tuple(float(h) for h in range(int(from_s), int(to_s) + 1, int(step_s)))


@pytest.mark.parametrize("knee_s", [61.0, 100.0, 137.0, 240.0, 300.0])
def test_monotone_pattern_gives_the_bisection_answer(knee_s: float) -> None:
    """Passing from a knee on, whatever the offset: the scan ends where the bisection does."""
    grid = (60.0, 90.0, 120.0, 180.0, 240.0, 360.0)
    scan, bisection = ScanSearch(grid, OFFSETS, 1.0), HeadwaySearch(grid, 1.0)
    drive(scan, lambda h, _o: h >= knee_s)
    drive(bisection, lambda h, _o: h >= knee_s)
    assert scan.min_headway_s == bisection.min_headway_s == math.ceil(knee_s)
    assert scan.status == bisection.status == "ok"
    assert math.isnan(scan.isolated_min_headway_s)


def test_sbahn_pattern_reports_the_stable_region_and_the_isolated_window() -> None:
    """Pass / fail / pass: the minimum is the stable region's edge, the window reported too."""
    scan = ScanSearch(grid_s(300, 1500, 100), OFFSETS, 1.0)
    drive(scan, sbahn)
    result = scan.result()
    assert scan.min_headway_s == 1199.0
    assert result.stable_from_s == 1200.0
    assert scan.isolated_min_headway_s == result.isolated_min_headway_s == 500.0
    assert scan.status == "ok, isolated window at 500 s"
    assert result.pattern == "fail 300-400 s, pass 500-700 s, fail 800-1100 s, pass 1200-1500 s"


def test_the_bisection_alone_would_stop_in_the_window() -> None:
    """Why the scan exists: on the same grid the bisection reports the isolated window."""
    bisection = HeadwaySearch(grid_s(300, 1500, 100), 1.0)
    drive(bisection, sbahn)
    assert bisection.min_headway_s == 406.0


def test_an_offset_that_passes_where_offset_zero_fails_is_the_best() -> None:
    """Half a headway apart the directions pass from 100 s, together only from 200 s."""
    def passes(h: float, o: float) -> bool:
        return h >= 200.0 or (h >= 100.0 and o == 0.5 * h)

    scan = ScanSearch(grid_s(60, 300, 60), OFFSETS, 1.0)
    drive(scan, passes)
    assert scan.min_headway_s == 100.0
    assert scan.best_offset_s == 50.0
    assert scan.result().best_offset_frac == 0.5
    assert scan.best(120.0) == Probe(120.0, 0.0, 0.0, True, 60.0)


def test_every_grid_headway_is_asked_at_every_offset_first() -> None:
    """The first trials are the grid x offsets, the offset a fraction of the headway."""
    scan = ScanSearch((100.0, 200.0), (0.0, 0.5), 1.0)
    assert scan.trials() == (Trial(100.0, 0.0), Trial(100.0, 50.0), Trial(200.0, 0.0),
                             Trial(200.0, 100.0))


@pytest.mark.parametrize(("passes", "status", "minimum_s"), [
    (lambda h, o: False, "no passing headway", math.nan),
    (lambda h, o: True, "passes at every probed headway", 60.0),
    (lambda h, o: h < 200.0, "no stable region: fails at the largest scanned headway, "
     "isolated window at 60 s", math.nan),
])
def test_edge_patterns(passes: Verdict, status: str, minimum_s: float) -> None:
    """Nothing passes, everything passes, and a pattern that fails at the top of the grid."""
    scan = ScanSearch(grid_s(60, 300, 60), OFFSETS, 1.0)
    drive(scan, passes)
    assert scan.status == status
    assert scan.min_headway_s == pytest.approx(minimum_s, nan_ok=True)


def test_pattern_text_groups_equal_verdicts() -> None:
    assert pattern_text([(60.0, True)]) == "pass 60 s"


# --- the [sweep] keys -------------------------------------------------------------------------

def study_error(tmp_path: Path, sweep: str) -> StudyError:
    path = tmp_path / "study.toml"
    path.write_text("[sweep]\n" + sweep + ONE_SCHEME, encoding="utf-8")
    with pytest.raises(StudyError) as info:
        load_study(path)
    return info.value


@pytest.mark.parametrize(("sweep", "field", "words"), [
    ('search = "scan"\n', "sweep.scan_from_s", ["needs scan_headways_s"]),
    ('search = "scan"\nscan_from_s = 60\nscan_to_s = 120\n', "sweep.scan_step_s",
     ["needs scan_headways_s"]),
    ('search = "grid"\n', "sweep.search", ["'grid'", "'bisection'", "'scan'"]),
    ('scan_headways_s = [60, 90]\n', "sweep.scan_headways_s", ['only with search = "scan"']),
    ('offsets = [0.5]\n', "sweep.offsets", ['only with search = "scan"']),
    ('search = "scan"\nscan_headways_s = [90, 60]\n', "sweep.scan_headways_s",
     ["strictly increasing"]),
    ('search = "scan"\nscan_headways_s = [60, 90]\nscan_step_s = 10\n', "sweep.scan_step_s",
     ["not both"]),
    ('search = "scan"\nscan_from_s = 120\nscan_to_s = 60\nscan_step_s = 10\n',
     "sweep.scan_to_s", ["above scan_from_s"]),
    ('search = "scan"\nscan_from_s = 60\nscan_to_s = 90\nscan_step_s = 60\n',
     "sweep.scan_step_s", ["at least two"]),
    ('search = "scan"\nscan_headways_s = [60, 90]\noffsets = [0.0, 1.0]\n',
     "sweep.offsets[1]", ["less than 1"]),
    ('search = "scan"\nscan_headways_s = [60, 90]\noffsets = [0.5, 0.5]\n',
     "sweep.offsets", ["distinct"]),
])
def test_bad_scan_keys_name_the_key(tmp_path: Path, sweep: str, field: str,
                                    words: list[str]) -> None:
    """One one-line StudyError naming the [sweep] key that is wrong."""
    err = study_error(tmp_path, sweep)
    assert err.field == field
    assert "\n" not in str(err)
    for word in words:
        assert word in str(err)


def test_scan_keys_default_to_the_bisection() -> None:
    sweep = Study.model_validate({"schemes": [{"type": "fixed-block"}]}).sweep
    assert (sweep.search, sweep.offsets) == ("bisection", (0.0, 0.25, 0.5, 0.75))


def test_a_scan_range_includes_its_end() -> None:
    sweep = Study.model_validate({"schemes": [{"type": "fixed-block"}], "sweep": {
        "search": "scan", "scan_from_s": "1 min", "scan_to_s": 120, "scan_step_s": 30,
        "offsets": [0.5, 0.0]}}).sweep
    assert sweep.scan_grid_s() == (60.0, 90.0, 120.0)
    assert sweep.offsets == (0.0, 0.5)


# --- the timetable offset ---------------------------------------------------------------------

def spec_of(study: Study, headway_s: float, offset_s: float = 0.0) -> RunSpec:
    return run_spec(study, plans_of(study)[0], headway_s, offset_s=offset_s)


STUDY = Study.model_validate({"schemes": [{"type": "fixed-block"}],
                              "timetable": {"trains_per_direction": 3}})


def test_offset_shifts_the_second_direction_only() -> None:
    """Train k of the second direction departs at k * headway + offset."""
    times = {(d.direction, d.vehicle_id): d.time_s for d in timetable(spec_of(STUDY, 100, 30))}
    assert [times[("up", f"up_{k:03d}")] for k in range(3)] == [0.0, 100.0, 200.0]
    assert [times[("down", f"down_{k:03d}")] for k in range(3)] == [30.0, 130.0, 230.0]


def test_offset_zero_keeps_the_timetable_and_the_run_key() -> None:
    """No offset: the departures and the run key of a spec built before the offset existed."""
    spec = spec_of(STUDY, 100)
    assert "offset" not in repr(spec.timetable) and "offset" not in spec.run_id
    assert [d.time_s for d in timetable(spec)] == [0.0, 0.0, 100.0, 100.0, 200.0, 200.0]
    shifted = spec_of(STUDY, 100, 25)
    assert "offset_s=25" in repr(shifted.timetable) and "offset 25 s" in shifted.run_id
    assert run_key(spec, "v") != run_key(shifted, "v")


def test_a_negative_offset_is_refused() -> None:
    with pytest.raises(ValueError, match="offset_s"):
        Timetable(100.0, 2, 30.0, ("up", "down"), True, offset_s=-1.0)


# --- the engine runs a scan through its executor and store ------------------------------------

class PatternExecutor:
    """Stands in for the simulation: every train 1000 s, 10 % late where ``passes`` says no."""

    def __init__(self, passes: Verdict) -> None:
        self.passes = passes
        self.specs: list[RunSpec] = []

    def submit(self, spec: RunSpec) -> Future[RunRecords]:
        self.specs.append(spec)
        t = spec.timetable
        lone = t.trains_per_direction == 1
        run_s = 1000.0 if lone or self.passes(t.headway_s, t.offset_s) else 1100.0
        times = tuple(RunTime(f"{d}_{k}", d, 0.0, run_s, spec.mix[0].name)
                      for d in t.directions for k in range(t.trains_per_direction))
        future: Future[RunRecords] = Future()
        future.set_result(RunRecords(spec.run_id, spec.scheme.label, t.headway_s, (), times,
                                     1, 0.0, spec.seed))
        return future

    def shutdown(self) -> None:
        pass


class MemoryStore(RunStore):
    """A run store that keeps nothing: every run goes to the executor."""

    def save(self, key: str, spec: RunSpec, records: RunRecords) -> None:
        pass


def test_engine_runs_the_scan_and_its_tables(tmp_path: Path) -> None:
    """Grid x offsets through the executor, the report run at the best offset, scan table."""
    study = Study.model_validate({
        "schemes": [{"type": "fixed-block"}], "timetable": {"trains_per_direction": 2},
        "sweep": {"search": "scan", "scan_headways_s": [100, 200, 300], "offsets": [0, 0.5],
                  "resolution_s": 25}})
    executor = PatternExecutor(lambda h, o: h >= 300.0 or (h >= 150.0 and o == 0.5 * h))
    engine = Engine(MemoryStore(tmp_path / "runs"), executor, "test", progress=lambda _: None)
    result = engine.run(sweep_points(study))
    summary, scan = summary_table(result), scan_table(result)
    assert summary.loc[0, "min_headway_s"] == 150.0
    assert summary.loc[0, "best_offset_s"] == 75.0
    assert summary.loc[0, "pass_fail_pattern"] == "fail 100 s, pass 200-300 s"
    assert len(scan[scan["stage"] == "scan"]) == 6
    report = executor.specs[-1].timetable
    assert (report.headway_s, report.offset_s) == (150.0, 75.0)
    fig = pass_fail_figure(scan.assign(point=None), summary.iloc[0], "fixed-block")
    lines = [line.get_xdata()[0] for line in fig.axes[0].get_lines()]
    discard_figure(fig)
    assert lines == [150.0]  # the reported minimum; no isolated window
