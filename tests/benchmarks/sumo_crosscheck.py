"""Our minimum headway against plain SUMO's own rail signals, found by the same search.

Shared by ``bench_sumo_crosscheck.py`` and ``tests/test_sumo_crosscheck.py``
(docs/benchmarks.md, "Cross-check against plain SUMO").

Both sides go through the tool's own sweep engine (capacity.run.engine): the same study, the
same unimpeded runs (one train per direction), the same bisection or scan
(capacity.analysis.headway, capacity.analysis.scan) and the same verdict
(capacity.analysis.headway.judge: a headway passes when no train's run time exceeds its
direction's unimpeded one by more than ``[sweep] tolerance``).  Only the ``Simulate`` the
engine's executor calls differs:

- **ours**: ``traci_control.worker.simulate``, our controller with its fixed-block scheme;
- **plain SUMO**: :func:`simulate_plain`, which runs the same ``RunSpec`` without any
  controller: the same network file with SUMO's own rail signals in charge
  (``sumo_signals=True``), the same vType, the same departures
  (``traci_control.simulation.timetable``: both directions, the same offset), and station
  stops of the same dwell as SUMO ``<stop>``s.  Each train's run time is read from SUMO's
  stop-output: its scheduled departure to the start of its stop at the last station, as ours
  is (capacity.run.records.RunTime).  A run still going long after its last departure is
  stopped and fails its headway, as ours does.

The braking is matched: the study's train brakes at one rate, service = emergency (SUMO's
vType ``decel`` is the emergency rate, traci_control.routes.vtype_xml), so SUMO's driver
and ours (the fixed-block driver's service curve, no reaction time) brake alike.
"""

from __future__ import annotations

import math
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from capacity.apps.study_run import versions
from capacity.core.units import mphps_to_mps2
from capacity.model.stock import SERVICE_BRAKE_MPHPS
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
#: §3.2 parts H+I), made its emergency rate too, so the vType ``decel`` is the service rate.
DECEL_MPS2: Final = mphps_to_mps2(SERVICE_BRAKE_MPHPS)
#: The plain-SUMO side's label in its runs (its run keys differ from ours by it).
PLAIN_VERSIONS: Final = "plain SUMO rail signals"
#: The allowance per stop of the free run time the deadline is built on
#: (traci_control.simulation._free_run_s: dwell + 60 s per station).
STOP_ALLOWANCE_S: Final = 60.0


def matched_stock(length_m: float) -> dict[str, Any]:
    """The study's ``[rolling_stock]``: the LRV braking at DECEL_MPS2 for service and
    emergency alike."""
    return {"name": "lrv", "length_m": length_m, "service_decel_mps2": DECEL_MPS2,
            "emergency_decel_mps2": DECEL_MPS2}


def crosscheck_study(network: Mapping[str, Any], *, length_m: float, trains: int,
                     directions: tuple[str, ...], block_length_m: float,
                     sweep: Mapping[str, Any], dwell_s: float = 30.0) -> Study:
    """A study of one scheme: 2-aspect fixed block at ``block_length_m``, matched braking."""
    return Study.model_validate({
        "name": "sumo-crosscheck",
        "network": dict(network),
        "rolling_stock": matched_stock(length_m),
        "timetable": {"trains_per_direction": trains, "dwell_s": dwell_s,
                      "directions": list(directions), "stop_at_stations": True},
        "schemes": [{"type": "fixed-block", "aspects": 2, "block_length_m": block_length_m}],
        "sweep": dict(sweep),
    })


@dataclass(frozen=True, slots=True)
class Side:
    """One side's answer: the engine's result for the scheme, and the wall time."""

    name: str
    result: SchemeResult
    runs: int
    wall_s: float

    @property
    def min_headway_s(self) -> float:
        return self.result.min_headway_s


def search(name: str, study: Study, simulate: Simulate, jobs: int, versions_text: str
           ) -> Side:
    """The study's headway search with ``simulate`` as the simulation, in ``jobs`` spawned
    worker processes and a fresh run store."""
    with tempfile.TemporaryDirectory(prefix="crosscheck-") as tmp:
        executor = LocalExecutor(jobs, simulate)
        t0 = time.perf_counter()
        try:
            engine = Engine(RunStore(Path(tmp)), executor, versions_text, force=True,
                            progress=lambda _line: None, report_runs=False)
            result = run_study(study, engine)
        finally:
            executor.shutdown()
        wall_s = time.perf_counter() - t0
    ((_point, scheme),) = result.results
    return Side(name, scheme, sum(r.status == "ran" for r in result.runs), wall_s)


def ours(study: Study, jobs: int) -> Side:
    from traci_control.worker import simulate

    return search("ours", study, simulate, jobs, versions())


def plain(study: Study, jobs: int) -> Side:
    return search("plain SUMO", study, simulate_plain, jobs, PLAIN_VERSIONS)


def difference_pct(ours_s: float, sumo_s: float) -> float:
    """Ours against SUMO's, in % of SUMO's."""
    return 100.0 * (ours_s - sumo_s) / sumo_s


# --- the plain-SUMO simulation (runs in a spawned worker: libsumo is one per process) -------


def simulate_plain(spec: RunSpec) -> RunRecords:
    """One run of ``spec`` in plain SUMO (see the module docstring); module-level, so that
    the executor pickles it by name."""
    net = built_network(spec)
    tracks = {d: track_database(net, d) for d in spec.timetable.directions}
    trips = planned_trips(spec, tracks)
    with tempfile.TemporaryDirectory(prefix="plain-sumo-") as tmp:
        out = Path(tmp)
        route_file = write_route_file(out / "trips.rou.xml", spec.mix,
                                      spec.mas_mps * MAX_SPEED_FACTOR,
                                      {d: net.routes[d] for d in tracks}, trips, net.vclass)
        outputs = [a for k in ("stop", "statistic")
                   for a in (f"--{k}-output", str(out / f"{k}.xml"))]
        command = sumo_api.sumo_command(
            net.net_file, net.additional_file, route_file, step_length_s=spec.step_length_s,
            seed=spec.seed, sumo_signals=True, extra=outputs,
            max_train_length_m=max(s.length_m for s in spec.mix) + 100.0)
        t0 = time.perf_counter()
        steps, end_s, finished = step_to_end(command, deadline_s(spec, tracks, trips))
        wall_s = time.perf_counter() - t0
        run_times = tuple(run_times_of(out / "stop.xml", trips, spec.stock.name))
        collisions = collisions_of(out / "statistic.xml")
    if collisions:
        raise RuntimeError(f"plain SUMO reports {collisions} collision(s) in {spec.run_id}")
    failure = "" if finished else (f"t={end_s:.1f} s: plain SUMO: trains still running long "
                                   "after the last departure (deadlock or stalled train)")
    return RunRecords(spec.run_id, spec.scheme.label, spec.timetable.headway_s, (), run_times,
                      steps, wall_s, spec.seed, tracks=tracks, failure=failure)


def planned_trips(spec: RunSpec, tracks: Mapping[str, TrackDatabase]) -> list[PlannedTrip]:
    """Our departures as SUMO trips: standing at the first station at the scheduled time
    (as the controller inserts them; no dwell there), a stop at every later station."""
    return [PlannedTrip(dep.vehicle_id, dep.direction, dep.time_s,
                        tracks[dep.direction].stations[0].stop_pos_m,
                        tuple(s.station_id for s in tracks[dep.direction].stations[1:]),
                        spec.timetable.dwell_s) for dep in timetable(spec)]


def deadline_s(spec: RunSpec, tracks: Mapping[str, TrackDatabase],
               trips: list[PlannedTrip]) -> float:
    """The last departure plus SLOWEST_RUN_FACTOR free runs, as traci_control.simulation.run
    stops ours."""
    length_m = max(t.length_m for t in tracks.values())
    n_stops = len(next(iter(tracks.values())).stations)
    free_s = length_m / spec.mas_mps + n_stops * (spec.timetable.dwell_s + STOP_ALLOWANCE_S)
    return max(t.depart_s for t in trips) + SLOWEST_RUN_FACTOR * free_s


def step_to_end(command: list[str], until_s: float) -> tuple[int, float, bool]:
    """Start SUMO, step until no train is expected any more or ``until_s``; (steps, end time,
    whether every train finished)."""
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


def run_times_of(stop_output: Path, trips: list[PlannedTrip], stock: str) -> list[RunTime]:
    """Scheduled departure to the start of the stop at the last station, per train."""
    last = {t.vehicle_id: t.stops[-1] for t in trips}
    trip_of = {t.vehicle_id: t for t in trips}
    times = []
    for stop in ET.parse(stop_output).getroot():
        vid = stop.get("id", "")
        if stop.get("busStop", stop.get("trainStop")) == last.get(vid):
            trip = trip_of[vid]
            times.append(RunTime(vid, trip.route_id, trip.depart_s, float(stop.get("started",
                                                                                "nan")),
                                 stock))
    return sorted(times, key=lambda r: r.train)


def collisions_of(statistic_output: Path) -> int:
    safety = ET.parse(statistic_output).getroot().find("safety")
    text = "0" if safety is None else safety.get("collisions", "0")
    return int(text) if math.isfinite(float(text)) else 0
