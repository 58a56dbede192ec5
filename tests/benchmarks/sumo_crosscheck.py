"""Our minimum headway against plain SUMO's own rail signals, found by the same search.

Shared by ``bench_sumo_crosscheck.py`` and ``tests/test_sumo_crosscheck.py``
(docs/benchmarks.md, "Cross-check against plain SUMO").

Both sides go through the tool's own sweep engine (capacity.run.engine) on the same study: the
same unimpeded runs (one train per direction, one direction at a time where they share
track), the same bisection or scan (capacity.analysis.headway, capacity.analysis.scan) and
the same verdict (capacity.analysis.headway.judge: a headway passes when no train's run time
exceeds its direction's unimpeded one by more than ``[sweep] tolerance``).  Only the
``Simulate`` the engine's executor calls differs:

- **ours**: ``traci_control.worker.simulate``, our controller, fixed block (``Layout.aspects``)
  on the network's signals;
- **plain SUMO**: :func:`simulate_plain`, the same ``RunSpec`` without any controller: the
  same network file with SUMO's own rail signals in charge (``sumo_signals=True``), the same
  vType, the same departures (``traci_control.simulation.timetable``: both directions, the
  same offset) and, if the timetable stops, a ``<stop>`` of the same dwell at every station
  after the first.  A train's run time runs from its scheduled departure to the start of its
  stop at the last station (stop-output) or, without stops, to its front passing the last
  station's stopping point (vehroute-output's exit times), as ours does
  (capacity.run.records.RunTime).  A run still going long after its last departure is
  stopped and fails its headway, as ours is.

On a line with a terminal (``[network] terminal = "scissors"``, networks/terminal.py) one SUMO
vehicle runs both services of a train: the inbound route into its platform (``up`` or
``up_p2``, in turn as ours: traci_control.simulation.timetable), then the platform edge's bidi
twin and on by the route out of that platform (``BuiltNetwork.turnbacks``), with a stop of
``[timetable] layover_s`` at the terminal.  SUMO reverses a train standing on a bidi edge whose
route goes on by that edge's twin, its front where its rear was, as ours, but only where a
turn-around connection joins the two (SUMO docs, Simulation/Railways, "Reversing Direction";
without one it refuses the route: "No connection between edge 'up_03b4' and edge
'-up_03b4'").  The generator builds with ``--no-turnarounds``, so the plain side runs on a copy
of the net with those two connections added by netconvert (:func:`with_turnarounds`; nothing
else changes).  The inbound service runs to the start of its stop at the terminal.  The
outbound one (the same number: ``up_003`` turns back as ``down_003``) runs to the start of its
stop at its last station from the moment it leaves the terminal, as ours: SUMO's train leaves
its stop when the layover is over, whatever the starter shows, and draws up to it if it is at
danger, so it counts as leaving when it passes its starter less the time a lone train takes
from the end of its layover to there (:func:`free_to_starter_s`), never before the layover is
over.  A wait at the starter then lengthens the layover, as in ours, and only the slower
start from the starter counts as delay.

The braking is matched: the train brakes at one rate, service = emergency = DECEL_MPS2
(SUMO's vType ``decel`` is the emergency rate, traci_control.routes.vtype_xml), so SUMO's
driver and ours (the fixed-block driver's service curve, no reaction time, no margin) brake
alike.  So is the traction: the train is a custom one with the LRV's values and no traction
data, so that ours, like SUMO's Krauss vType, accelerates at its constant maximum (the LRV's
2 mphps) and not along the LRV's tractive-effort curve (docs/models/traction.md), which plain
SUMO's vType cannot follow.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import sumolib

from capacity.core.units import ft_to_m, mphps_to_mps2
from capacity.model.stock import LRV_TRAIN_LENGTH_FT, SERVICE_BRAKE_MPHPS, lrv
from capacity.model.track import TrackDatabase
from capacity.run.engine import Engine, run_study
from capacity.run.executors import LocalExecutor, Simulate
from capacity.run.records import RunRecords, RunTime
from capacity.run.spec import MAX_SPEED_FACTOR, RunSpec, built_network
from capacity.run.store import RunStore
from capacity.run.sweep import SchemeResult
from capacity.study.schema import Study
from networks.build import BuiltNetwork, netconvert_options
from networks.trackdb import track_database
from traci_control import sumo_api
from traci_control.routes import PlannedTrip, write_route_file
from traci_control.simulation import SLOWEST_RUN_FACTOR, run_routes, timetable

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
    layover_s: float | None = None  # with a terminal: [timetable] layover_s
    aspects: int = 2

    def study(self) -> Study:
        """One scheme, fixed block of ``aspects`` (2) at ``block_length_m``, braking and
        traction matched to SUMO's."""
        layover = {} if self.layover_s is None else {"layover_s": self.layover_s}
        like_lrv = lrv(self.length_m)
        return Study.model_validate({
            "name": "sumo-crosscheck",
            "network": dict(self.network),
            "rolling_stock": {"name": "custom", "length_m": self.length_m,
                              "max_accel_mps2": like_lrv.max_accel_mps2,
                              "service_decel_mps2": DECEL_MPS2,
                              "emergency_decel_mps2": DECEL_MPS2,
                              "mass_kg": like_lrv.mass_kg},
            "timetable": {"trains_per_direction": self.trains, "dwell_s": self.dwell_s,
                          "directions": list(self.directions),
                          "stop_at_stations": self.stopping, **layover},
            "schemes": [{"type": "fixed-block", "aspects": self.aspects,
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
    tracks = {r: track_database(net, r) for r in run_routes(net, spec.timetable.directions)}
    trips = planned_trips(spec, net, tracks)
    with tempfile.TemporaryDirectory(prefix="plain-sumo-") as tmp:
        out = Path(tmp)
        net_file = with_turnarounds(net, tracks, out) if net.turnbacks else net.net_file
        to_starter_s = free_to_starter_s(spec, net, tracks, net_file, out)
        t0 = time.perf_counter()
        steps, end_s, finished = run_plain(spec, net, tracks, trips, net_file, out)
        wall_s = time.perf_counter() - t0
        collisions = collisions_of(out / "statistic.xml")
        run_times = tuple(run_times_of(out, net, trips, tracks, spec.stock.name, to_starter_s))
    if collisions:
        raise RuntimeError(f"plain SUMO reports {collisions} collision(s) in {spec.run_id}")
    failure = "" if finished else (f"t={end_s:.1f} s: plain SUMO: trains still running long "
                                   "after the last departure (deadlock or stalled train)")
    return RunRecords(spec.run_id, spec.scheme.label, spec.timetable.headway_s, (), run_times,
                      steps, wall_s, spec.seed, tracks=tracks, failure=failure)


def run_plain(spec: RunSpec, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase],
              trips: list[PlannedTrip], net_file: Path, out: Path) -> tuple[int, float, bool]:
    """Run ``trips`` in SUMO under its own rail signals, the outputs into ``out``; (steps,
    end time, whether every train finished: step_to_end)."""
    routes = {r: sumo_route(net, tracks, r) for r in dict.fromkeys(t.route_id for t in trips)}
    route_file = write_route_file(out / "trips.rou.xml", spec.mix,
                                  spec.mas_mps * MAX_SPEED_FACTOR, routes, trips, net.vclass)
    if net.turnbacks:
        set_layovers(route_file, net, tracks, spec.timetable.layover_s or 0.0)
    outputs = [a for k in ("stop", "statistic", "vehroute")
               for a in (f"--{k}-output", str(out / f"{k}.xml"))]
    command = sumo_api.sumo_command(
        net_file, net.additional_file, route_file, step_length_s=spec.step_length_s,
        seed=spec.seed, sumo_signals=True,
        extra=[*outputs, "--vehroute-output.exit-times", "true"],
        max_train_length_m=max(s.length_m for s in spec.mix) + 100.0)
    return step_to_end(command, deadline_s(spec, net, tracks, trips))


def planned_trips(spec: RunSpec, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase]
                  ) -> list[PlannedTrip]:
    """Our departures as SUMO trips (``planned_trip``), each on the route ours gives it."""
    if net.turnbacks and not spec.timetable.stop_at_stations:
        raise ValueError("a line with a terminal is compared with station stops only")
    return [planned_trip(spec, net, tracks, dep.vehicle_id, dep.route_id, dep.time_s)
            for dep in timetable(spec, net)]


def planned_trip(spec: RunSpec, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase],
                 vehicle_id: str, route: str, depart_s: float) -> PlannedTrip:
    """A train standing at its route's first station at ``depart_s`` (where the controller
    inserts ours, no dwell there), a stop at every later station if the timetable stops; one
    turning back at a terminal stops on at every station of its route out after the first
    (the platform it stands at)."""
    stations = tracks[route].stations
    stops = [s.station_id for s in stations[1:]] if spec.timetable.stop_at_stations else []
    if route in net.turnbacks:
        stops += [s.station_id for s in tracks[net.turnbacks[route]].stations[1:]]
    return PlannedTrip(vehicle_id, route, depart_s, stations[0].stop_pos_m, tuple(stops),
                       spec.timetable.dwell_s)


def deadline_s(spec: RunSpec, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase],
               trips: list[PlannedTrip]) -> float:
    """The last departure plus SLOWEST_RUN_FACTOR free runs (twice that where trains turn
    back: they run the line twice), where traci_control.simulation.run stops ours."""
    length_m = max(t.length_m for t in tracks.values())
    n_stops = len(next(iter(tracks.values())).stations)
    free_s = length_m / spec.mas_mps + n_stops * (spec.timetable.dwell_s + STOP_ALLOWANCE_S)
    legs = 2.0 if net.turnbacks else 1.0
    return max(t.depart_s for t in trips) + legs * SLOWEST_RUN_FACTOR * free_s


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


# --- a terminal: one SUMO vehicle in, reversing at its platform, and out ------------------


def terminal_stop(tracks: Mapping[str, TrackDatabase], route: str) -> str:
    """The trainStop a route into a terminal ends at (its platform's)."""
    return tracks[route].stations[-1].station_id


def platform_edge(track: TrackDatabase) -> str:
    """The edge an inbound train stands on at the terminal (the one ending at its stop)."""
    return edge_ending_at(track, track.stations[-1].stop_pos_m)


def starter_edge(track: TrackDatabase) -> str:
    """The edge a route out of the terminal starts by, up to the platform's starter (its
    first signal)."""
    return edge_ending_at(track, track.signal_positions_m[0])


def twin_of(edge_id: str) -> str:
    """A bidi edge's twin (netconvert's ``-<id>``)."""
    return edge_id[1:] if edge_id.startswith("-") else f"-{edge_id}"


def sumo_route(net: BuiltNetwork, tracks: Mapping[str, TrackDatabase], route: str
               ) -> tuple[str, ...]:
    """A route's edges; for one into a terminal, up to its platform edge, then on by the
    route out of that platform from the platform edge's twin (where SUMO reverses)."""
    if route not in net.turnbacks:
        return net.routes[route]
    inbound, outbound = net.routes[route], net.routes[net.turnbacks[route]]
    edge = platform_edge(tracks[route])
    if twin_of(edge) != starter_edge(tracks[net.turnbacks[route]]):
        raise ValueError(f"{net.turnbacks[route]} does not leave by {twin_of(edge)}")
    return (*inbound[:inbound.index(edge) + 1], *outbound[outbound.index(twin_of(edge)):])


def with_turnarounds(net: BuiltNetwork, tracks: Mapping[str, TrackDatabase], out: Path) -> Path:
    """A copy of the net with a turn-around connection from each terminal platform edge to
    its twin, SUMO's condition for reversing there (the generator builds with
    ``--no-turnarounds``): netconvert on the net file itself, with its own options (the bidi
    edges are in the net already)."""
    if net.spec is None:
        raise ValueError("a terminal is compared on a generated line only")
    edges = [platform_edge(tracks[r]) for r in net.turnbacks]
    connections = "".join(f'    <connection from="{e}" to="{twin_of(e)}" fromLane="0" '
                          'toLane="0"/>\n' for e in edges)
    con_file = out / "turnarounds.con.xml"
    con_file.write_text(f"<connections>\n{connections}</connections>\n", encoding="utf-8")
    options = list(netconvert_options(net.spec))
    options[options.index("--railway.topology.all-bidi") + 1] = "false"
    net_file = out / "turnarounds.net.xml"
    result = subprocess.run([sumolib.checkBinary("netconvert"), "-s", str(net.net_file),
                             "-x", str(con_file), "-o", str(net_file), *options],
                            capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"netconvert (turn-arounds) failed:\n{result.stderr}")
    return net_file


def set_layovers(route_file: Path, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase],
                 layover_s: float) -> None:
    """Make each train's stop at its terminal platform last the layover (not the dwell)."""
    terminal_stops = {terminal_stop(tracks, r) for r in net.turnbacks}
    tree = ET.parse(route_file)
    for stop in tree.getroot().iter("stop"):
        if stop.get("trainStop") in terminal_stops:
            stop.set("duration", f"{layover_s:.1f}")
    tree.write(route_file, encoding="utf-8")


def free_to_starter_s(spec: RunSpec, net: BuiltNetwork, tracks: Mapping[str, TrackDatabase],
                      net_file: Path, out: Path) -> dict[str, float]:
    """Per route into the terminal, how long a lone train takes from the end of its layover
    (it reverses) to its front passing the platform's starter: one probe run each (module
    docstring)."""
    free_s = {}
    for route in net.turnbacks:
        folder = out / f"probe-{route}"
        folder.mkdir()
        trip = planned_trip(spec, net, tracks, f"probe_{route}", route, 0.0)
        run_plain(spec, net, tracks, [trip], net_file, folder)
        ended_s = stop_times(folder / "stop.xml")[trip.vehicle_id, terminal_stop(tracks, route)][1]
        passed_s = exit_times(folder / "vehroute.xml")[trip.vehicle_id][
            starter_edge(tracks[net.turnbacks[route]])]
        free_s[route] = passed_s - ended_s
    return free_s


# --- run times from SUMO's outputs --------------------------------------------------------


def run_times_of(out: Path, net: BuiltNetwork, trips: list[PlannedTrip],
                 tracks: Mapping[str, TrackDatabase], stock: str,
                 to_starter_s: Mapping[str, float]) -> list[RunTime]:
    """Each train's scheduled departure to its arrival at, or passing, the last station (a
    train turning back: both its services, ``turnback_run_times``)."""
    if net.turnbacks:
        return sorted(turnback_run_times(out, net, trips, tracks, stock, to_starter_s),
                      key=lambda r: r.train)
    stopping = bool(trips) and bool(trips[0].stops)
    ends = (stop_starts(out / "stop.xml", trips) if stopping
            else passing_times(out / "vehroute.xml", trips, tracks))
    return sorted((RunTime(t.vehicle_id, t.route_id, t.depart_s, ends[t.vehicle_id], stock)
                   for t in trips if t.vehicle_id in ends), key=lambda r: r.train)


def turnback_run_times(out: Path, net: BuiltNetwork, trips: list[PlannedTrip],
                       tracks: Mapping[str, TrackDatabase], stock: str,
                       to_starter_s: Mapping[str, float]) -> list[RunTime]:
    """A train's inbound service: its scheduled departure to the start of its stop at the
    terminal.  Its outbound one (the same number): from the moment it leaves the terminal
    to the start of its stop at the last station.  It leaves when it passes its starter less
    a lone train's time from reversing to there (``to_starter_s``), and not before its
    layover is over: a wait at the starter lengthens the layover, as in ours."""
    stops, exits = stop_times(out / "stop.xml"), exit_times(out / "vehroute.xml")
    times = []
    for t in trips:
        outbound = net.turnbacks[t.route_id]
        terminal = stops.get((t.vehicle_id, terminal_stop(tracks, t.route_id)))
        if terminal is None:
            continue
        times.append(RunTime(t.vehicle_id, net.service_of(t.route_id), t.depart_s, terminal[0],
                             stock))
        end = stops.get((t.vehicle_id, tracks[outbound].stations[-1].station_id))
        passed_s = exits.get(t.vehicle_id, {}).get(starter_edge(tracks[outbound]))
        if end is None or passed_s is None:
            continue
        leaves_s = max(terminal[1], passed_s - to_starter_s[t.route_id])
        number = t.vehicle_id.rsplit("_", 1)[-1]
        times.append(RunTime(f"{net.service_of(outbound)}_{number}", net.service_of(outbound),
                             leaves_s, end[0], stock))
    return times


def stop_times(stop_output: Path) -> dict[tuple[str, str], tuple[float, float]]:
    """When each train's stop at each trainStop began and ended (stop-output ``started``,
    ``ended``), by (train, trainStop)."""
    return {(s.get("id", ""), s.get("busStop", s.get("trainStop", ""))):
            (float(s.get("started", "nan")), float(s.get("ended", "nan")))
            for s in ET.parse(stop_output).getroot()}


def stop_starts(stop_output: Path, trips: list[PlannedTrip]) -> dict[str, float]:
    """When each train's stop at its last station began (stop-output ``started``)."""
    stops = stop_times(stop_output)
    return {t.vehicle_id: stops[t.vehicle_id, t.stops[-1]][0] for t in trips
            if (t.vehicle_id, t.stops[-1]) in stops}


def exit_times(vehroute_output: Path) -> dict[str, dict[str, float]]:
    """When each train's front left each edge of its route (vehroute-output exit times)."""
    times = {}
    for vehicle in ET.parse(vehroute_output).getroot().iter("vehicle"):
        route = vehicle.find("route")
        if route is None:
            continue
        edges, exits = route.get("edges", "").split(), route.get("exitTimes", "").split()
        if len(exits) == len(edges):
            times[vehicle.get("id", "")] = dict(zip(edges, map(float, exits), strict=True))
    return times


def passing_times(vehroute_output: Path, trips: list[PlannedTrip],
                  tracks: Mapping[str, TrackDatabase]) -> dict[str, float]:
    """When each train's front left the edge that ends at its last station's stopping point
    (vehroute-output exit times)."""
    edge = {d: edge_ending_at(t, t.stations[-1].stop_pos_m) for d, t in tracks.items()}
    exits = exit_times(vehroute_output)
    return {t.vehicle_id: exits[t.vehicle_id][edge[t.route_id]] for t in trips
            if edge[t.route_id] in exits.get(t.vehicle_id, {})}


def edge_ending_at(track: TrackDatabase, pos_m: float) -> str:
    """The route edge whose end (before the junction's internal lane) is at ``pos_m``."""
    for k, start_m in enumerate(track.edge_start_m[1:], start=1):
        if abs(start_m - JUNCTION_LANE_M - pos_m) < EDGE_END_TOL_M:
            return track.edges[k - 1]
    raise ValueError(f"{track.direction}: no edge ends at {pos_m:.1f} m")


def collisions_of(statistic_output: Path) -> int:
    """SUMO's count of collisions (statistic-output ``safety``)."""
    safety = ET.parse(statistic_output).getroot().find("safety")
    return 0 if safety is None else int(safety.get("collisions", "0"))
