"""``capacity run``: a validated study -> runs -> tables, charts, report in its output folder.

The output folder keeps ``runs/<key>/`` between invocations (capacity.run.store), so an
interrupted study resumes; tables, charts, ``metadata.json`` and ``report.html`` are rewritten
at the end of every complete invocation, each file atomically.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import pandas as pd

from capacity.braking.ieee1698 import sbd_breakdown
from capacity.core.errors import StudyError
from capacity.output.charts import headway_chart
from capacity.output.sbd_parameters import sbd_parameters_frame
from capacity.output.study_outputs import report_schemes, with_occupancy, write_charts, write_html
from capacity.run.engine import Engine, StudyResult, run_study
from capacity.run.executors import DaskExecutor, Executor, LocalExecutor, Simulate
from capacity.run.onboard_models import creep_reach_m
from capacity.run.plans import corridor_of, line_notes, network_for, run_spec, sbd_of
from capacity.run.results import tables, write_atomic, write_tables
from capacity.run.spec import SchemePlan
from capacity.run.statistical_plans import statistical_sbds
from capacity.run.store import RunStore
from capacity.run.sweep import plans_of
from capacity.run.tables import sbd_frame
from capacity.study.axes import sweep_points
from capacity.study.route_timetable import LineDirection, stop_order_problem
from capacity.study.schema import Study
from capacity.study.schemes import FixedBlockConfig
from networks.build import BuiltNetwork, sumo_version
from networks.trackdb import track_database

#: A train must be able to creep onto a terminal's stopping point at this speed at least
#: (_check_overrun).
CREEP_MPS = 0.5


@dataclass(frozen=True, slots=True)
class Outcome:
    summary: pd.DataFrame
    failed_runs: int
    wall_s: float


#: The tables report.html shows after the summary and the charts, in this order.
REPORT_TABLES: Final = ("line_notes", "train_delays", "sbd_parameters", "sweep", "scan",
                         "runs")


def versions() -> str:
    """The software a run's result depends on, for run keys and the report."""
    return (f"railway-capacity {importlib.metadata.version('railway-capacity')}, "
            f"SUMO {sumo_version()}")


def check_networks(path: Path, study: Study) -> tuple[int, tuple[str, ...]]:
    """Build (or find cached) every network the study needs; the count of distinct ones and
    their warnings (``platform_warnings``)."""
    nets: set[Path] = set()
    warnings: dict[str, None] = {}
    for point in sweep_points(study):
        for i, plan in enumerate(plans_of(point.study)):
            net = _network(path, point.study, plan, i)
            nets.add(net.net_file)
            warnings.update(dict.fromkeys(platform_warnings(point.study, net)))
    return len(nets), tuple(warnings)


def platform_warnings(study: Study, net: BuiltNetwork) -> list[str]:
    """A train that stops at stations longer than platforms it stops at (its tail stands off
    the platform: doors there cannot be used), one line per train type and direction."""
    if not study.timetable.stop_at_stations:
        return []
    warnings = []
    for stock in study.train_types():
        for direction in study.timetable.directions:
            short = [s for s in track_database(net, direction).stations
                     if s.platform_length_m < stock.length_m]
            if short:
                names = ", ".join(f"{s.name} {s.platform_length_m:.0f} m" for s in short[:3])
                more = f" and {len(short) - 3} more" if len(short) > 3 else ""
                warnings.append(f"train {stock.name!r} ({stock.length_m:.0f} m) is longer than "
                                f"{len(short)} platform(s) on {direction}: {names}{more}")
    return warnings


def _network(path: Path, study: Study, plan: SchemePlan, index: int) -> BuiltNetwork:
    """One scheme's network, every way it can be wrong turned into a StudyError."""
    if study.network.folder is not None and _own_blocks(study.schemes[index]):
        raise StudyError(str(path), f"schemes[{index}]", "a user network's blocks are its own "
                         "rail signals: remove block_length_m / signal_positions_m")
    if study.network.folder is None:
        try:  # the line itself ([network]: sections, stations, single track) before its signals
            corridor_of(study)
        except ValueError as exc:
            raise StudyError(str(path), "network", str(exc)) from None
    try:
        net = network_for(study, plan)
    except ValueError as exc:
        if study.network.folder is not None:
            raise StudyError(str(path), "network.folder", str(exc)) from None
        key = "network"
        if not plan.kind.moving_block:
            key = f"schemes[{index}].block_length_m"
            if plan.signal_positions_m is not None:
                key = f"schemes[{index}].signal_positions_m"
        raise StudyError(str(path), key, str(exc)) from None
    _check_routes(path, study, net)
    _check_schedules(path, study, net)
    _check_train_fits(path, study, net)
    _check_terminal(path, study, net)
    _check_overrun(path, study, plan, net)
    if not plan.kind.moving_block and study.network.folder is not None:
        for direction in study.timetable.directions:
            if not track_database(net, direction).signal_positions_m:
                raise StudyError(str(path), f"schemes[{index}]", "fixed block needs rail "
                                 f"signals; the user network has none on {direction}")
    return net


def _check_routes(path: Path, study: Study, net: BuiltNetwork) -> None:
    """Every direction of the timetable is a route of the network."""
    for direction in study.timetable.directions:
        if direction not in net.routes:
            raise StudyError(str(path), "timetable.directions",
                             f"{direction!r} is not a route of the network: it has "
                             f"{', '.join(sorted(net.routes))}")


def _check_schedules(path: Path, study: Study, net: BuiltNetwork) -> None:
    """The given trains' stops are stops of their direction after its first, in running
    order (a route file's were checked on loading, capacity.study.route_timetable); no named
    or scheduled trains at a terminal (they would change names and schedules there)."""
    given = study.timetable.departures
    if net.turnbacks and any(d.name or d.stops for d in given):
        raise StudyError(str(path), "timetable.departures", "trains turning back at a "
                         "terminal take no name or stops")
    for i, d in enumerate(given):
        if not d.stops:
            continue
        stops = tuple(s.station_id for s in track_database(net, d.direction).stations)
        line = LineDirection(d.direction, net.routes[d.direction], stops[1:])
        if problem := stop_order_problem([s.stop for s in d.stops], line):
            raise StudyError(str(path), f"timetable.departures[{i}].stops", problem)


def _check_terminal(path: Path, study: Study, net: BuiltNetwork) -> None:
    """At a terminal: a layover, no timetable of its own for the services that turn back
    there, and every train on a terminal platform (networks.terminal)."""
    if not net.turnbacks:
        return
    t = study.timetable
    turned = net.turned_back
    if missing := sorted(turned - set(t.directions)):
        raise StudyError(str(path), "timetable.directions", f"the trains turn back at the "
                         f"terminal as {', '.join(missing)} trains: list it too")
    if not t.stop_at_stations:
        raise StudyError(str(path), "timetable.stop_at_stations", "the trains stop at the "
                         "terminal to turn back there: it must be true with a terminal")
    if t.layover_s is None:
        raise StudyError(str(path), "timetable.layover_s", "the line has a terminal: give "
                         "the least time a train stands there before it leaves again")
    if given := sorted(turned & ({d.direction for d in t.departures} | set(t.phases))):
        key = "timetable.departures" if t.departures else "timetable.phases"
        raise StudyError(str(path), key, f"{', '.join(given)}: its trains are those turning "
                         "back at the terminal; they have no departures or phase of their own")
    length_m = max(s.length_m for s in study.train_types())
    platform_m = net.spec.platform_length_m if net.spec is not None else math.inf
    if length_m > platform_m:
        raise StudyError(str(path), "rolling_stock.length_m", f"a {length_m:.0f} m train does "
                         f"not fit on the terminal's {platform_m:.0f} m platforms")


def _check_overrun(path: Path, study: Study, plan: SchemePlan, net: BuiltNetwork) -> None:
    """A train stops at a terminal platform short of its MA, the buffer stop: its on-board
    model must still let it creep on (``CREEP_MPS``) there, so the overrun must exceed the
    model's reach at that speed (capacity.run.onboard_models.creep_reach_m)."""
    if not net.turnbacks or net.spec is None:
        return
    spec = run_spec(study, plan, study.timetable.headway_s, 1)
    need_m = creep_reach_m(spec, CREEP_MPS)
    if need_m >= net.spec.buffer_overrun_m:
        raise StudyError(str(path), "network.buffer_overrun_m",
                         f"{plan.label}: its trains need {need_m:.1f} m to their movement "
                         f"authority to move at all ({CREEP_MPS} m/s), so with the buffer stop "
                         f"{net.spec.buffer_overrun_m:g} m beyond the stopping point they "
                         f"could never reach it; give at least {math.ceil(need_m)} m")


def _check_train_fits(path: Path, study: Study, net: BuiltNetwork) -> None:
    """A train is inserted standing at its first station: its whole length must fit behind."""
    length_m = max(s.length_m for s in study.train_types())
    for direction in study.timetable.directions:
        room_m = track_database(net, direction).stations[0].stop_pos_m
        if length_m > room_m:
            raise StudyError(str(path), "rolling_stock.length_m",
                             f"a {length_m:.0f} m train does not fit behind the first station "
                             f"({room_m:.0f} m of track on {direction}); lengthen "
                             "network.entry_track_m")


def _own_blocks(config: object) -> bool:
    return isinstance(config, FixedBlockConfig) and (
        config.block_length_m is not None or config.signal_positions_m is not None)


def executor_for(study: Study, jobs: int | None, dask: str | None, simulate: Simulate
                 ) -> Executor:
    """Dask when a scheduler address is given, else local processes (all cores by default)."""
    if dask is not None:
        return DaskExecutor(dask, simulate)
    return LocalExecutor(jobs or study.simulation.jobs or os.cpu_count() or 1, simulate)


def run(path: Path, study: Study, out_dir: Path, executor: Executor, force: bool) -> Outcome:
    """Every run of the study (finished ones reused), then the tables, charts and report."""
    started = time.perf_counter()
    engine = Engine(RunStore(out_dir / "runs"), executor, versions(), force)
    try:
        result = run_study(study, engine)
    except BaseException:  # interrupted (capacity.apps.signals) or broken: stop the runs now
        executor.abort()
        raise
    executor.shutdown()
    frames = tables(result)
    by_point = report_schemes(result)
    frames["summary"] = with_occupancy(study, result, frames["summary"], by_point)
    frames["sbd_breakdown"] = sbd_frame(sbd_breakdown(study.network.mas_mps, sbd_of(study)))
    frames["sbd_parameters"] = sbd_parameters_frame(study.train_sbds(), statistical_sbds(study))
    if notes := line_notes(study):
        frames["line_notes"] = pd.DataFrame({"note": notes})
    write_tables(out_dir, frames)
    chart_files = []
    headway_png = _headway_chart(study, result, out_dir)
    if headway_png is not None:
        chart_files.append(("Capacity per signalling scheme", headway_png,
                            "TPH per scheme, Appendix C diamonds; run time against headway"))
    chart_files += write_charts(study, result, frames, out_dir / "charts", by_point)
    wall_s = time.perf_counter() - started
    _write_json(out_dir / "metadata.json", _metadata(path, study, result, wall_s))
    seeds = tuple(sorted({p.seed for p in result.points}))
    write_html(out_dir / "report.html", path, study, frames["summary"], chart_files,
               {name: frames[name] for name in REPORT_TABLES if name in frames},
               seeds, wall_s)
    return Outcome(frames["summary"], result.failed, wall_s)


def _headway_chart(study: Study, result: StudyResult, out_dir: Path) -> Path | None:
    """The headway chart of the first point's schemes that have a minimum headway."""
    first = result.points[0]
    schemes = [r for p, r in result.results if p is first and math.isfinite(r.min_headway_s)]
    if not schemes:
        return None
    return headway_chart(schemes, study.sweep.tolerance, out_dir / study.outputs.chart,
                         f"{study.name}: minimum headway per signalling scheme")


def _metadata(path: Path, study: Study, result: StudyResult, wall_s: float) -> dict[str, object]:
    return {
        "study_file": str(path),
        "study": study.model_dump(mode="json"),
        "corridor": dataclasses.asdict(corridor_of(study)),
        "seeds": sorted({p.seed for p in result.points}),
        "versions": versions(),
        "runs": {status: sum(1 for r in result.runs if r.status == status)
                 for status in ("ran", "cached", "failed")},
        "wall_s": wall_s,
        "randomness": "trains and SUMO are deterministic (sigma=0, speedDev=0); each run's "
                      "seed is SUMO's --seed and seeds the numpy Generator of its adhesion "
                      "sensor and observation noise",
    }


def _write_json(path: Path, data: dict[str, object]) -> None:
    """``data`` as JSON, atomically and readable by others (capacity.run.results.write_atomic)."""
    text = json.dumps(data, indent=2, default=str) + "\n"
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
