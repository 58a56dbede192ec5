"""Simulation lifecycle: network -> SUMO -> timetable insertion -> control loop -> records.

``run(spec)`` is self-contained so that it can run in a worker process (libsumo is one
simulation per process, docs/models/sumo.md).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from capacity.core.errors import OperationalFailure, SafetyViolation
from capacity.model.schemes import INTERVENTIONS, Separation
from capacity.model.stock import RollingStock
from capacity.model.track import TrackDatabase
from capacity.model.track_graph import TrackGraph
from capacity.run.records import RunRecords
from capacity.run.spec import (
    MAX_SPEED_FACTOR,
    RunSpec,
    SchemePlan,
    built_network,
)
from networks.build import BuiltNetwork
from networks.track_graph import track_graph
from networks.trackdb import track_database
from traci_control import sumo_api
from traci_control.controller import Controller, ControlRules, Entering, TrainTypes
from traci_control.onboard_systems import OnboardSystems, onboard_systems, route_authority
from traci_control.route_authority import RouteAuthority, RouteSections
from traci_control.routes import type_id_of, write_route_file
from traci_control.schemes import FixedBlock, MovingBlock, SignallingScheme
from traci_control.train_records import passages_of, run_time_of

SLOWEST_RUN_FACTOR = 4.0  # a run longer than this times the free run time is a deadlock
# SUMO's accel/decel caps for PTC freight: above anything the freight physics commands
PTC_SUMO_CAP_MPS2 = 3.0


@dataclass(frozen=True, slots=True)
class Departure:
    vehicle_id: str
    direction: str
    time_s: float
    train_type: int = 0  # index into RunSpec.mix (and the vType id, routes.type_id_of)


def timetable(spec: RunSpec) -> list[Departure]:
    """The departures: the given timetable, or every ``headway_s`` in each direction, each
    shifted by its offset and phase (capacity.run.spec.Timetable.shift_s)."""
    t, n_types = spec.timetable, len(spec.mix)
    shift_s = {d: t.shift_s(d) for d in t.directions}
    if t.departures:
        count: dict[str, int] = {}
        given = []
        for time_s, direction, train_type in sorted(t.departures):
            k = count[direction] = count.get(direction, -1) + 1
            given.append(Departure(f"{direction}_{k:03d}", direction, time_s, train_type))
        return sorted(given, key=lambda dep: (dep.time_s, dep.vehicle_id))
    return sorted(
        (
            Departure(f"{d}_{k:03d}", d, k * t.headway_s + shift_s[d], k % n_types)
            for k in range(t.trains_per_direction)
            for d in t.directions
        ),
        key=lambda dep: (dep.time_s, dep.vehicle_id),
    )


def make_scheme(plan: SchemePlan, track: TrackDatabase) -> SignallingScheme:
    """The scheme of a plan; fixed-block boundaries are the network's signals + route end."""
    if plan.kind.moving_block:
        return MovingBlock(plan.margin_m)
    if not track.signal_positions_m:
        raise ValueError(f"{plan.label}: the network of direction {track.direction} has no signals")
    return FixedBlock((*track.signal_positions_m, track.length_m), plan.aspects, plan.overlap_m)


@contextmanager
def sumo_session(
    spec: RunSpec,
    network: BuiltNetwork | None = None,
) -> Iterator[dict[str, TrackDatabase]]:
    """Start SUMO on the run's network with the train type and routes; close it after."""
    net = network or built_network(spec)
    directions = spec.timetable.directions
    tracks = {d: track_database(net, d) for d in directions}
    with tempfile.TemporaryDirectory(prefix="capacity-run-") as tmp:
        route_file = write_route_file(
            Path(tmp) / "trains.rou.xml",
            _sumo_stocks(spec),
            spec.mas_mps * MAX_SPEED_FACTOR,
            {d: net.routes[d][_first_stop_edge(t):] for d, t in tracks.items()},
            vclass=net.vclass,
        )
        sumo_api.start(
            sumo_api.sumo_command(
                net.net_file,
                net.additional_file,
                route_file,
                step_length_s=spec.step_length_s,
                seed=spec.seed,
                sumo_signals=False,
                max_train_length_m=max(s.length_m for s in spec.mix) + 100.0,
            )
        )
        try:
            yield tracks
        finally:
            sumo_api.close()


def _first_stop_edge(track: TrackDatabase) -> int:
    """The index of the route edge a train stands on at its first stop: SUMO's route for
    the direction starts there (``departPos`` counts along a route's first edge)."""
    stop_m = track.stations[0].stop_pos_m
    return max(k for k, start_m in enumerate(track.edge_start_m) if start_m < stop_m)


def insertion_offset_m(track: TrackDatabase) -> float:
    """Where a train is put, its front at its first stop: metres along SUMO's route's first
    edge (the route position of the stop less that edge's)."""
    return track.stations[0].stop_pos_m - track.edge_start_m[_first_stop_edge(track)]


def _sumo_stocks(spec: RunSpec) -> tuple[RollingStock, ...]:
    """The vTypes: a PTC freight train's SUMO caps stand aside for its own physics."""
    if spec.ptc is None:
        return spec.mix
    return tuple(dataclasses.replace(s, max_accel_mps2=PTC_SUMO_CAP_MPS2,
                                     emergency_decel_mps2=PTC_SUMO_CAP_MPS2) for s in spec.mix)


def run(spec: RunSpec, network: BuiltNetwork | None = None) -> RunRecords:
    """Simulate one timetable under one scheme; raise SafetyViolation on any violation.  A
    timetable that cannot be run to its end (a deadlock, trains stalled) stops there: its
    records say why (``RunRecords.failure``) and hold the trains that finished."""
    net = network or built_network(spec)
    with sumo_session(spec, net) as tracks:
        wall0 = time.perf_counter()
        sim = Simulation(spec, tracks, graph=track_graph(net.net_file, net.additional_file))
        deadline_s = sim.last_departure_s + SLOWEST_RUN_FACTOR * _free_run_s(spec, tracks)
        failure = ""
        try:
            while not sim.done:
                if sim.step() > deadline_s:
                    raise OperationalFailure("trains still running long after the last "
                                             "departure (deadlock or stalled train)")
        except SafetyViolation as exc:
            raise SafetyViolation(f"run {spec.run_id}: {exc}") from None
        except OperationalFailure as exc:
            failure = f"t={sumo_api.time_s():.1f} s: {exc}"
        return _records(spec, sim, tracks, time.perf_counter() - wall0, failure)


class Simulation:
    """The step loop of a started SUMO session: insert due trains, step, control."""

    def __init__(
        self,
        spec: RunSpec,
        tracks: Mapping[str, TrackDatabase],
        schemes: Mapping[str, SignallingScheme] | None = None,
        graph: TrackGraph | None = None,
    ) -> None:
        """``graph``: the network's track graph, for the interlocking (None: no interlocking,
        the trains of each direction see only each other, as on separate tracks)."""
        self._tracks = tracks
        self._pending = timetable(spec)
        self._waiting: dict[str, Departure] = {}
        self.last_departure_s = self._pending[-1].time_s
        self._lengths_m = [s.length_m for s in spec.mix]
        routes = None if graph is None else route_authority(spec, tracks, graph)
        sections = None if graph is None else RouteSections.of(graph, tracks)
        self.systems = onboard_systems(spec, tracks)
        self.controller = _controller(spec, tracks, self.systems, schemes, routes, sections)
        self.steps = 0

    @property
    def done(self) -> bool:
        return not (self._pending or self._waiting or self.controller.active)

    def step(self) -> float:
        """One simulation step; returns the new time in s."""
        self._insert_due(sumo_api.time_s())
        time_s = sumo_api.step()
        self.steps += 1
        for vid in sumo_api.departed_ids():
            dep = self._waiting.pop(vid)
            length_m = sumo_api.take_control(vid)
            depart_pos_m = self._tracks[dep.direction].stations[0].stop_pos_m
            self.controller.admit(vid, dep.direction, dep.time_s, depart_pos_m, length_m,
                                  dep.train_type)
        for vid in sumo_api.arrived_ids():
            self.controller.retire(vid, time_s)
        _check_collisions(time_s)
        self.controller.step(time_s)
        return time_s


    def _insert_due(self, now_s: float) -> None:
        """Put every due train on the track whose starter signal clears: the first due one
        of each direction, once its predecessor is in and its MA lies ahead of it (a train
        held at the starter keeps its scheduled departure: the wait is delay).  The trains
        SUMO has not put in yet count as standing at their first stops."""
        blocked: set[str] = {d.direction for d in self._waiting.values()}
        for dep in [d for d in self._pending if d.time_s <= now_s + 1e-9]:
            if dep.direction in blocked:
                continue
            blocked.add(dep.direction)
            entering = [self._entering(d) for d in self._waiting.values()]
            if not self.controller.admits(dep.vehicle_id, dep.direction, dep.time_s,
                                          self._lengths_m[dep.train_type], dep.train_type,
                                          entering):
                self.controller.held_at_starter(dep.direction)
                continue
            self._pending.remove(dep)
            sumo_api.add_train(dep.vehicle_id, dep.direction, type_id_of(dep.train_type),
                               insertion_offset_m(self._tracks[dep.direction]))
            self._waiting[dep.vehicle_id] = dep


    def _entering(self, dep: Departure) -> Entering:
        return Entering(dep.vehicle_id, dep.direction, dep.time_s,
                        self._lengths_m[dep.train_type], dep.train_type)


def _controller(
    spec: RunSpec,
    tracks: Mapping[str, TrackDatabase],
    systems: OnboardSystems,
    schemes: Mapping[str, SignallingScheme] | None = None,
    routes: RouteAuthority | None = None,
    sections: RouteSections | None = None,
) -> Controller:
    rules = ControlRules(
        dt_s=spec.step_length_s,
        dwell_s=spec.timetable.dwell_s,
        stopping=spec.timetable.stop_at_stations,
        speed_tolerance_mps=spec.speed_tolerance_mps,
    )
    types = TrainTypes(tuple(s.service_decel_mps2 for s in spec.mix),
                       tuple(s.emergency_decel_mps2 for s in spec.mix))
    if schemes is None:
        schemes = {d: make_scheme(spec.scheme, t) for d, t in tracks.items()}
    controller = Controller(tracks, schemes, systems.supervision, rules, types, routes,
                            sections=sections)
    if spec.record_trajectories:
        controller.trajectories = []
    return controller


def _check_collisions(time_s: float) -> None:
    colliding = sumo_api.colliding_ids()
    if colliding:
        raise SafetyViolation(
            f"t={time_s:.1f} s: SUMO reports a collision of {', '.join(colliding)}"
        )


def _free_run_s(spec: RunSpec, tracks: Mapping[str, TrackDatabase]) -> float:
    length_m = max(t.length_m for t in tracks.values())
    n_stops = len(next(iter(tracks.values())).stations)
    return length_m / spec.mas_mps + n_stops * (spec.timetable.dwell_s + 60.0)


def _records(spec: RunSpec, sim: Simulation, tracks: dict[str, TrackDatabase],
             wall_s: float, failure: str = "") -> RunRecords:
    controller, systems = sim.controller, sim.systems
    trains = sorted(controller.finished, key=lambda t: t.vehicle_id)
    passages = [p for t in trains for p in passages_of(t, tracks[t.direction])]
    run_times = [
        r for t in trains
        if (r := run_time_of(t, len(tracks[t.direction].stations), spec.mix[t.train_type].name))
        is not None
    ]
    freight, etcs = systems.freight, systems.etcs
    return RunRecords(
        run_id=spec.run_id,
        scheme=spec.scheme.label,
        headway_s=spec.timetable.headway_s,
        passages=tuple(passages),
        run_times=tuple(run_times),
        steps=sim.steps,
        wall_s=wall_s,
        seed=spec.seed,
        approaches=tuple(a for t in trains for a in t.approaches),
        brake_limited_steps=controller.brake_limited_steps,
        observations=systems.adhesion.observations if systems.adhesion else 0,
        interventions=_interventions(systems),
        ptc_predictions=freight.predictions if freight else 0,
        supervision=tuple(etcs.rows or ()) if etcs else (),
        trajectories=tuple(controller.trajectories or ()),
        tracks=dict(tracks),
        held_s=dict(sorted(controller.held_s.items())),
        failure=failure,
    )


def _interventions(systems: OnboardSystems) -> dict[str, int]:
    """The run's on-board interventions by counter (capacity.model.schemes.INTERVENTIONS)."""
    counts: dict[str, int] = {}
    if (freight := systems.freight) is not None:
        counts |= _by_key(Separation.PTC, freight.enforcements, freight.emergencies)
    if (etcs := systems.etcs) is not None:
        counts |= _by_key(Separation.ETCS, etcs.sbi_interventions, etcs.ebi_interventions)
    return counts


def _by_key(system: Separation, *counts: int) -> dict[str, int]:
    """A system's counts under its counters' keys, in the order INTERVENTIONS lists them."""
    return {i.key: n for i, n in zip(INTERVENTIONS[system], counts, strict=True)}
