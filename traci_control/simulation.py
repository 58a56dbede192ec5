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
    run_tmp_prefix,
)
from networks.build import BuiltNetwork
from networks.track_graph import track_graph
from networks.trackdb import track_database
from traci_control import sumo_api
from traci_control.controller import Controller, ControlRules, Entering, TrainTypes
from traci_control.departures import Departure, run_routes, timetable
from traci_control.onboard_systems import OnboardSystems, onboard_systems, route_authority
from traci_control.route_authority import RouteAuthority, RouteSections
from traci_control.routes import type_id_of, write_route_file
from traci_control.schemes import FixedBlock, MovingBlock, SignallingScheme
from traci_control.train_records import passages_of, run_time_of
from traci_control.turnbacks import Terminal, Turnback, cycle_s

__all__ = ["Departure", "Simulation", "run", "run_routes", "sumo_session", "timetable"]

SLOWEST_RUN_FACTOR = 4.0  # a run longer than this times the free run time is a deadlock
# SUMO's accel/decel caps for PTC freight: above anything the freight physics commands
PTC_SUMO_CAP_MPS2 = 3.0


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
    tracks = {r: track_database(net, r) for r in run_routes(net, spec.timetable.directions)}
    with tempfile.TemporaryDirectory(prefix=run_tmp_prefix()) as tmp:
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
        sim = Simulation(spec, tracks, graph=track_graph(net.net_file, net.additional_file),
                         net=net)
        legs = 2.0 if net.turnbacks else 1.0  # a train turning back runs the line twice
        deadline_s = sim.last_departure_s + legs * SLOWEST_RUN_FACTOR * _free_run_s(spec, tracks)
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
        net: BuiltNetwork | None = None,
    ) -> None:
        """``graph``: the network's track graph, for the interlocking (None: no interlocking,
        the trains of each direction see only each other, as on separate tracks); ``net``:
        the network, for its terminal (turnbacks) and routes (``tracks`` is by route)."""
        self._tracks = tracks
        self._pending = timetable(spec, net)
        self._waiting: dict[str, Departure] = {}
        self._terminal = None if net is None else Terminal.of(net, spec.timetable.layover_s)
        terminal_routes = self._terminal.turn_at_m(tracks) if self._terminal else {}
        self._sumo_routes: set[str] = set()  # the routes from an edge added for insertions
        self.turns: list[Turnback] = []
        self._turned: set[str] = set()  # the trains taken off to turn back
        # the last scheduled departure: from a first station, or (a given train) a later stop
        self.last_departure_s = max(
            [self._pending[-1].time_s, *(st.until_s for dep in self._pending
                                         for st in dep.stop_times if st.until_s is not None)])
        self._lengths_m = [s.length_m for s in spec.mix]
        routes = None if graph is None else route_authority(spec, tracks, graph,
                                                            frozenset(terminal_routes))
        sections = None if graph is None else RouteSections.of(graph, tracks)
        self.systems = onboard_systems(spec, tracks)
        self.controller = _controller(spec, tracks, self.systems, schemes, routes, sections,
                                      terminal_routes,
                                      net.services if net is not None else None)
        self.steps = 0

    @property
    def done(self) -> bool:
        return not (self._pending or self._waiting or self.controller.active)

    def step(self) -> float:
        """One simulation step; returns the new time in s."""
        self._turn_back(sumo_api.time_s())
        self._insert_due(sumo_api.time_s())
        time_s = sumo_api.step()
        self.steps += 1
        for vid in sumo_api.departed_ids():
            dep = self._waiting.pop(vid)
            length_m = sumo_api.take_control(vid)
            self.controller.admit(vid, dep.route_id, dep.time_s, self._front_m(dep), length_m,
                                  dep.train_type, dep.direction, self._entering(dep))
        for vid in sumo_api.arrived_ids():
            if vid not in self._turned:  # SUMO lists a train taken off as arrived, too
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
            if not self.controller.admits(dep.vehicle_id, dep.route_id, dep.time_s,
                                          self._lengths_m[dep.train_type], dep.train_type,
                                          entering):
                self.controller.held_at_starter(dep.route_id)
                continue
            self._pending.remove(dep)
            self._put_on(dep)

    def _put_on(self, dep: Departure) -> None:
        """Insert the train: at its first stop on its route, or (turning back) on a route
        from the edge its front stands on (SUMO counts ``departPos`` on a route's first edge)."""
        track = self._tracks[dep.route_id]
        route_id = dep.route_id
        offset_m = insertion_offset_m(track)
        if dep.front_m is not None:
            k = max(i for i, start_m in enumerate(track.edge_start_m) if start_m < dep.front_m)
            route_id, offset_m = f"{dep.route_id}@{k}", dep.front_m - track.edge_start_m[k]
            if route_id not in self._sumo_routes:
                sumo_api.add_route(route_id, track.edges[k:])
                self._sumo_routes.add(route_id)
        sumo_api.add_train(dep.vehicle_id, route_id, type_id_of(dep.train_type), offset_m)
        self._waiting[dep.vehicle_id] = dep

    def _front_m(self, dep: Departure) -> float:
        if dep.front_m is not None:
            return dep.front_m
        return self._tracks[dep.route_id].stations[0].stop_pos_m

    def _entering(self, dep: Departure) -> Entering:
        return Entering(dep.vehicle_id, dep.route_id, dep.time_s,
                        self._lengths_m[dep.train_type], dep.train_type, self._front_m(dep),
                        dep.precedence, dep.hold_to_m, dep.boards_ahead, dep.stop_times)

    def _call_ahead_s(self, dep: Departure) -> float:
        """How long before it is due a turnback's route out is called: 0 from a tail track,
        else the controller's call ahead for a train standing where it turns back."""
        if self._terminal is None or self._terminal.tail_track or dep.front_m is None:
            return 0.0
        return self.controller.call_ahead_s(dep.train_type, dep.route_id, dep.front_m)

    def _turn_back(self, now_s: float) -> None:
        """Every train standing at a terminal whose layover is (nearly) over leaves as its
        next service, once that service's starter clears (networks.terminal): it is taken off
        its inbound route and put on the outbound one where it stands, its rear now its front.
        At a stub platform its route out is called ahead of the layover's end (as early as a
        train arriving at the top speed calls its route, less the time to draw up to the
        starter, so the two claim the terminal's junctions in the order they are due there:
        :meth:`_call_ahead_s`); put on then, it stands until the layover is over.  Its
        departure is when the layover is over or, if its starter clears only later, that
        moment: the planner times a terminal's departures for when the route out is free, so
        a wait for the starter lengthens the layover (it holds the platform), not the delay."""
        if self._terminal is None:
            return
        for train, arrive_s in self.controller.at_terminal():
            ready_s = arrive_s + self._terminal.layover_s
            dep = self._terminal.outbound(train, ready_s, self._tracks,
                                          self.controller.order_of(train))
            if now_s + 1e-9 < ready_s - self._call_ahead_s(dep):
                continue
            entering = [self._entering(d) for d in self._waiting.values()]
            if not self.controller.admits(dep.vehicle_id, dep.route_id, dep.time_s,
                                          train.length_m, dep.train_type, entering,
                                          self._entering(dep), train.vehicle_id):
                if now_s + 1e-9 >= ready_s:
                    self.controller.held_at_starter(dep.route_id, self._front_m(dep))
                continue
            depart_s = max(now_s, ready_s)
            self.controller.retire(train.vehicle_id, now_s)
            sumo_api.remove_train(train.vehicle_id)
            self._turned.add(train.vehicle_id)
            self._put_on(dataclasses.replace(dep, time_s=depart_s))
            self.turns.append(Turnback(train.vehicle_id, dep.vehicle_id, arrive_s, depart_s))


def _controller(
    spec: RunSpec,
    tracks: Mapping[str, TrackDatabase],
    systems: OnboardSystems,
    schemes: Mapping[str, SignallingScheme] | None = None,
    routes: RouteAuthority | None = None,
    sections: RouteSections | None = None,
    terminal_routes: Mapping[str, float] | None = None,
    services: Mapping[str, str] | None = None,
) -> Controller:
    rules = ControlRules(
        dt_s=spec.step_length_s,
        dwell_s=spec.timetable.dwell_s,
        stopping=spec.timetable.stop_at_stations,
        speed_tolerance_mps=spec.speed_tolerance_mps,
        priorities=spec.timetable.priorities,
    )
    types = TrainTypes(tuple(s.service_decel_mps2 for s in spec.mix),
                       tuple(s.emergency_decel_mps2 for s in spec.mix),
                       spec.mix if spec.ptc is None else ())  # PTC freight: its own physics
    if schemes is None:
        schemes = {d: make_scheme(spec.scheme, t) for d, t in tracks.items()}
    controller = Controller(tracks, schemes, systems.supervision, rules, types, routes,
                            sections=sections, terminal_routes=terminal_routes,
                            services=services)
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
        cycle_s=cycle_s(sim.turns, run_times, spec.timetable.layover_s or 0.0),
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
