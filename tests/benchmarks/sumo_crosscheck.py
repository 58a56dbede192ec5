"""Our minimum headway against plain SUMO's own rail signals, found by the same search.

Shared by ``bench_sumo_crosscheck.py`` and ``tests/test_sumo_crosscheck.py``
(docs/benchmarks.md, "Cross-check against plain SUMO").

Both sides go through the tool's own sweep engine (capacity.run.engine) on the same study: the
same unimpeded runs (one train per direction, one direction at a time where they share
track), the same bisection or scan (capacity.analysis.headway, capacity.analysis.scan) and
the same verdict (capacity.analysis.headway.judge: a headway passes when no train's run time
exceeds its direction's unimpeded one by more than ``[sweep] tolerance``).  Only the
``Simulate`` the engine's executor calls differs:

- **ours**: ``traci_control.worker.simulate``, our controller, fixed block with 2 aspects on
  the network's signals;
- **plain SUMO**: :func:`simulate_plain`, the same ``RunSpec`` without any controller: the
  same network file with SUMO's own rail signals in charge (``sumo_signals=True``), the same
  vType, the same departures (``traci_control.simulation.timetable``: both directions, the
  same offset) and, if the timetable stops, a ``<stop>`` of the same dwell at every station
  after the first.  A train's run time runs from its scheduled departure to the start of its
  stop at the last station (stop-output) or, without stops, to its front passing the last
  station's stopping point (vehroute-output's exit times), as ours does
  (capacity.run.records.RunTime).  A run still going long after its last departure is
  stopped and fails its headway, as ours is.

The braking is matched: the train brakes at one rate, service = emergency = DECEL_MPS2
(SUMO's vType ``decel`` is the emergency rate, traci_control.routes.vtype_xml), so SUMO's
driver and ours (the fixed-block driver's service curve, no reaction time, no margin) brake
alike.
"""

from __future__ import annotations

import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from capacity.core.units import ft_to_m, mphps_to_mps2
from capacity.model.stock import LRV_TRAIN_LENGTH_FT, SERVICE_BRAKE_MPHPS
from capacity.model.track import TrackDatabase
from capacity.run.engine import Engine, run_study
from capacity.run.executors import LocalExecutor, Simulate
from capacity.run.records import RunRecords, RunTime
from capacity.run.spec import MAX_SPEED_FACTOR, RunSpec, built_network
from capacity.run.store import RunStore
from capacity.run.sweep import SchemeResult
from capacity.study.schema import Study
from networks.trackdb import track_database
from traci_control import sumo_api
from traci_control.routes import PlannedTrip, write_route_file
from traci_control.simulation import SLOWEST_RUN_FACTOR, timetable

#: The one braking rate of the cross-check: the LRV's service rate, 0.88 mphps (Thurston 2012
#: §3.2 parts H+I), made its emergency rate too, so that the vType ``decel`` is that rate.
DECEL_MPS2: Final = mphps_to_mps2(SERVICE_BRAKE_MPHPS)
LRV_LENGTH_M: Final = ft_to_m(LRV_TRAIN_LENGTH_FT)  # Thurston 2012 Appendix C: 800 ft
#: The allowance per station in the free run time the deadline is built on, as
#: traci_control.simulation._free_run_s: dwell + 60 s per station.
STOP_ALLOWANCE_S: Final = 60.0
JUNCTION_LANE_M: Final = 0.1  # SUMO's internal lane at every junction (docs/models/sumo.md)
EDGE_END_TOL_M: Final = 0.05


@dataclass(frozen=True, slots=True)
class Layout:
    """One line to compare on: a generated ``[network]``, its traffic and its search."""

    name: str
    network: Mapping[str, Any]
    directions: tuple[str, ...]
    sweep: Mapping[str, Any]
    trains: int = 10
    length_m: float = LRV_LENGTH_M
    block_length_m: float = 1000.0
    stopping: bool = True
    dwell_s: float = 30.0

    def study(self) -> Study:
        """One scheme, 2-aspect fixed block at ``block_length_m``, braking matched to SUMO's."""
        return Study.model_validate({
            "name": "sumo-crosscheck",
            "network": dict(self.network),
            "rolling_stock": {"name": "lrv", "length_m": self.length_m,
                              "service_decel_mps2": DECEL_MPS2,
                              "emergency_decel_mps2": DECEL_MPS2},
            "timetable": {"trains_per_direction": self.trains, "dwell_s": self.dwell_s,
                          "directions": list(self.directions),
                          "stop_at_stations": self.stopping},
            "schemes": [{"type": "fixed-block", "aspects": 2,
                         "block_length_m": self.block_length_m}],
            "sweep": dict(self.sweep),
        })


@dataclass(frozen=True, slots=True)
class Side:
    """One side's answer: the engine's result for the scheme, its runs and wall time."""

    name: str
    result: SchemeResult
    runs: int
    wall_s: float

    @property
    def min_headway_s(self) -> float:
        return self.result.min_headway_s

    @property
    def unimpeded_s(self) -> str:
        """The lone trains' run times, "up 611 s, down 611 s"."""
        return ", ".join(f"{k.split('|')[0]} {v:.0f} s" for k, v in self.result.unimpeded_s.items())

    @property
    def pattern(self) -> str:
        """A scan's pass/fail pattern over its grid ("" for a bisection)."""
        return self.result.scan.pattern if self.result.scan is not None else ""


@dataclass(frozen=True, slots=True)
class Comparison:
    layout: Layout
    sumo: Side
    ours: Side

    @property
    def difference_pct(self) -> float:
        """Ours against SUMO's minimum headway, in % of SUMO's."""
        return 100.0 * (self.ours.min_headway_s - self.sumo.min_headway_s) / (
            self.sumo.min_headway_s)


def compare(layout: Layout, jobs: int) -> Comparison:
    """Both sides' minimum headway on ``layout``, plain SUMO first."""
    study = layout.study()
    return Comparison(layout, plain(study, jobs), ours(study, jobs))


def ours(study: Study, jobs: int) -> Side:
    from traci_control.worker import simulate

    return search("ours", study, simulate, jobs)


def plain(study: Study, jobs: int) -> Side:
    return search("plain SUMO", study, simulate_plain, jobs)


def search(name: str, study: Study, simulate: Simulate, jobs: int) -> Side:
    """The study's headway search with ``simulate`` as its simulation: ``jobs`` spawned worker
    processes, a fresh run store, no report run."""
    with tempfile.TemporaryDirectory(prefix="crosscheck-") as tmp:
        executor = LocalExecutor(jobs, simulate)
        t0 = time.perf_counter()
        try:
            engine = Engine(RunStore(Path(tmp)), executor, f"sumo cross-check, {name}",
                            force=True, progress=lambda _line: None, report_runs=False)
            result = run_study(study, engine)
        finally:
            executor.shutdown()
        wall_s = time.perf_counter() - t0
    ((_point, scheme),) = result.results
    return Side(name, scheme, sum(r.status == "ran" for r in result.runs), wall_s)


# --- the plain-SUMO simulation, in a spawned worker (libsumo is one simulation per process) --


def simulate_plain(spec: RunSpec) -> RunRecords:
    """One run of ``spec`` in plain SUMO (module docstring); module-level, so that the
    executor pickles it by name."""
    net = built_network(spec)
    tracks = {d: track_database(net, d) for d in spec.timetable.directions}
    trips = planned_trips(spec, tracks)
    with tempfile.TemporaryDirectory(prefix="plain-sumo-") as tmp:
        out = Path(tmp)
        route_file = write_route_file(out / "trips.rou.xml", spec.mix,
                                      spec.mas_mps * MAX_SPEED_FACTOR,
                                      {d: net.routes[d] for d in tracks}, trips, net.vclass)
        outputs = [a for k in ("stop", "statistic", "vehroute")
                   for a in (f"--{k}-output", str(out / f"{k}.xml"))]
        command = sumo_api.sumo_command(
            net.net_file, net.additional_file, route_file, step_length_s=spec.step_length_s,
            seed=spec.seed, sumo_signals=True,
            extra=[*outputs, "--vehroute-output.exit-times", "true"],
            max_train_length_m=max(s.length_m for s in spec.mix) + 100.0)
        t0 = time.perf_counter()
        steps, end_s, finished = step_to_end(command, deadline_s(spec, tracks, trips))
        wall_s = time.perf_counter() - t0
        collisions = collisions_of(out / "statistic.xml")
        run_times = tuple(run_times_of(out, trips, tracks, spec.stock.name))
    if collisions:
        raise RuntimeError(f"plain SUMO reports {collisions} collision(s) in {spec.run_id}")
    failure = "" if finished else (f"t={end_s:.1f} s: plain SUMO: trains still running long "
                                   "after the last departure (deadlock or stalled train)")
    return RunRecords(spec.run_id, spec.scheme.label, spec.timetable.headway_s, (), run_times,
                      steps, wall_s, spec.seed, tracks=tracks, failure=failure)


def planned_trips(spec: RunSpec, tracks: Mapping[str, TrackDatabase]) -> list[PlannedTrip]:
    """Our departures as SUMO trips: standing at the first station at the scheduled time
    (where the controller inserts them, no dwell there), a stop at every later station if
    the timetable stops."""
    stopping = spec.timetable.stop_at_stations
    return [PlannedTrip(dep.vehicle_id, dep.direction, dep.time_s,
                        tracks[dep.direction].stations[0].stop_pos_m,
                        tuple(s.station_id for s in tracks[dep.direction].stations[1:])
                        if stopping else (), spec.timetable.dwell_s)
            for dep in timetable(spec)]


def deadline_s(spec: RunSpec, tracks: Mapping[str, TrackDatabase],
               trips: list[PlannedTrip]) -> float:
    """The last departure plus SLOWEST_RUN_FACTOR free runs, where
    traci_control.simulation.run stops ours."""
    length_m = max(t.length_m for t in tracks.values())
    n_stops = len(next(iter(tracks.values())).stations)
    free_s = length_m / spec.mas_mps + n_stops * (spec.timetable.dwell_s + STOP_ALLOWANCE_S)
    return max(t.depart_s for t in trips) + SLOWEST_RUN_FACTOR * free_s


def step_to_end(command: list[str], until_s: float) -> tuple[int, float, bool]:
    """Start SUMO, step until no train is expected any more or past ``until_s``; (steps, end
    time, whether every train finished)."""
    sumo_api.start(command)
    try:
        steps, now_s = 0, sumo_api.time_s()
        while sumo_api.min_expected_number() > 0:
            if now_s > until_s:
                return steps, now_s, False
            now_s = sumo_api.step()
            steps += 1
        return steps, now_s, True
    finally:
        sumo_api.close()


def run_times_of(out: Path, trips: list[PlannedTrip], tracks: Mapping[str, TrackDatabase],
                 stock: str) -> list[RunTime]:
    """Each train's scheduled departure to its arrival at, or passing, the last station."""
    stopping = bool(trips) and bool(trips[0].stops)
    ends = (stop_starts(out / "stop.xml", trips) if stopping
            else passing_times(out / "vehroute.xml", trips, tracks))
    return sorted((RunTime(t.vehicle_id, t.route_id, t.depart_s, ends[t.vehicle_id], stock)
                   for t in trips if t.vehicle_id in ends), key=lambda r: r.train)


def stop_starts(stop_output: Path, trips: list[PlannedTrip]) -> dict[str, float]:
    """When each train's stop at its last station began (stop-output ``started``)."""
    last = {t.vehicle_id: t.stops[-1] for t in trips}
    return {s.get("id", ""): float(s.get("started", "nan"))
            for s in ET.parse(stop_output).getroot()
            if s.get("busStop", s.get("trainStop")) == last.get(s.get("id", ""))}


def passing_times(vehroute_output: Path, trips: list[PlannedTrip],
                  tracks: Mapping[str, TrackDatabase]) -> dict[str, float]:
    """When each train's front left the edge that ends at its last station's stopping point
    (vehroute-output exit times)."""
    edge = {d: edge_ending_at(t, t.stations[-1].stop_pos_m) for d, t in tracks.items()}
    direction = {t.vehicle_id: t.route_id for t in trips}
    times = {}
    for vehicle in ET.parse(vehroute_output).getroot().iter("vehicle"):
        vid, route = vehicle.get("id", ""), vehicle.find("route")
        if route is None or vid not in direction:
            continue
        edges, exits = route.get("edges", "").split(), route.get("exitTimes", "").split()
        target = edge[direction[vid]]
        if target in edges and len(exits) == len(edges):
            times[vid] = float(exits[edges.index(target)])
    return times


def edge_ending_at(track: TrackDatabase, pos_m: float) -> str:
    """The route edge whose end (before the junction's internal lane) is at ``pos_m``."""
    for k, start_m in enumerate(track.edge_start_m[1:], start=1):
        if abs(start_m - JUNCTION_LANE_M - pos_m) < EDGE_END_TOL_M:
            return track.edges[k - 1]
    raise ValueError(f"{track.direction}: no edge ends at {pos_m:.1f} m (the last station)")


def collisions_of(statistic_output: Path) -> int:
    """SUMO's count of collisions (statistic-output ``safety``)."""
    safety = ET.parse(statistic_output).getroot().find("safety")
    return 0 if safety is None else int(safety.get("collisions", "0"))
