"""The train-control loop: every step, for every train, MA -> permitted speed -> command.

The controller owns the live per-train records (traci_control.live_train).  Each step it
  1. checks the safety invariants of the step just simulated against what it granted
     (traci_control.step_checks):
     no front beyond the MA, no speed above the permitted speed + tolerance (where the rail
     may limit the brakes, a train over its curve while braking as hard as the rail allows is
     counted in ``brake_limited_steps`` instead);
  2. asks the signalling scheme for every train's MA (per direction: following on the same
     track) and, on a network with shared track or conflicting movements, lowers it to the
     interlocking's limit (traci_control.route_authority: opposing trains, single-track
     direction locks, junction conflicts), and, for fixed block with a route setting time,
     cuts it at the first signal whose route is not set yet (traci_control.route_setting);
  3. advances each train's operating state machine (traci_control.trains) and works out the
     ceiling its driver keeps to: civil speed limit and station stop;
  4. hands every train to the run's supervision (traci_control.supervision: the on-board
     model, the adhesion loop, ETCS or PTC freight), which says what to command SUMO, capped
     at what the train's traction reaches in the step (traci_control.traction_limit);
  5. while the MA limits a train, tracks the approach's safety margin
     (capacity.run.records.Approach) and counts the time it is held, by the section its MA
     ends on (the bottleneck: ``held_s``).
SUMO is reached only through the port (traci_control.port): observe, set_speed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from capacity.braking.onboard import ServiceBrakingModel, line_speed_mps
from capacity.model.track import TrackDatabase
from traci_control import sumo_api
from traci_control.control_inputs import ControlRules, Entering, TrainTypes
from traci_control.live_train import ControlledTrain, close_approach, record_margin
from traci_control.port import TrainPort
from traci_control.route_authority import Order, RouteAuthority, RoutedTrain, RouteSections
from traci_control.schemes import SignallingScheme
from traci_control.step_checks import MA_TOLERANCE_M, StepLimits, over_curve_at_brake_limit
from traci_control.supervision import Command, Supervision, TrainStep
from traci_control.traction_limit import TractionLimit
from traci_control.trains import (
    STANDSTILL_MPS,
    STOP_TOLERANCE_M,
    EventKind,
    advance,
    initial_state,
    running_to_first_stop,
    scheduled_stops,
    stop_target_m,
)

__all__ = ["ControlRules", "Controller", "Entering", "TrainTypes"]

Trajectory = tuple[str, str, float, float, float, float, float, float]


class Controller:
    def __init__(
        self,
        tracks: Mapping[str, TrackDatabase],
        scheme: Mapping[str, SignallingScheme],
        supervision: Supervision,
        rules: ControlRules,
        types: TrainTypes,
        routes: RouteAuthority | None = None,
        port: TrainPort = sumo_api,
        sections: RouteSections | None = None,
        terminal_routes: Mapping[str, float] | None = None,
        services: Mapping[str, str] | None = None,
    ) -> None:
        """``terminal_routes``: the routes that end at a terminal's buffer stop (their MA ends
        there), each with where its trains stand to turn back: after their last stop, or
        beyond it at the end of a tail track (traci_control.turnbacks);
        ``services``: route -> the timetable direction its trains run as, where it differs
        (networks.build.BuiltNetwork.services)."""
        self._tracks, self._scheme, self._supervision = tracks, scheme, supervision
        self._terminal_routes = dict(terminal_routes or {})
        self._priorities = dict(rules.priorities)
        self._services = dict(services or {})
        self._rules, self._types, self._routes, self._port = rules, types, routes, port
        self._sections = sections
        self.brake_limited_steps = 0
        #: train-seconds trains were held by their MA, by the section it ended on (the one
        #: they waited to enter); a train held at its starter counts on its first section
        self.held_s: dict[str, float] = {}
        self.trajectories: list[Trajectory] | None = None  # a list when the run records them
        self._stations = [ServiceBrakingModel(b, rules.dt_s) for b in types.service_mps2]
        self._limits = [StepLimits(rules.speed_tolerance_mps, supervision.rail_limited, b,
                                   rules.dt_s) for b in types.brakes_mps2]
        self._traction = (TractionLimit(tracks, types.traction, rules.dt_s)
                          if types.traction else None)
        self._stops = {d: _stops_m(t, self._terminal_routes.get(d)) for d, t in tracks.items()}
        self._dwells = {
            d: tuple(rules.dwell_s if s.dwell_s is None else s.dwell_s for s in t.stations)
            + (rules.dwell_s,) * (len(self._stops[d]) - len(t.stations))
            for d, t in tracks.items()
        }
        self._trains: dict[str, ControlledTrain] = {}
        self.finished: list[ControlledTrain] = []

    def admit(
        self,
        vehicle_id: str,
        direction: str,
        scheduled_depart_s: float,
        depart_pos_m: float,
        length_m: float,
        train_type: int = 0,
        service: str = "",
        entering: Entering | None = None,
    ) -> None:
        """Take a train SUMO has just inserted (front at ``depart_pos_m``) on route
        ``direction`` under control; ``service``: the timetable direction it runs as;
        ``entering``: how it was let on (a turnback's precedence and route out)."""
        train = ControlledTrain(vehicle_id, direction, scheduled_depart_s, depart_pos_m,
                                length_m, initial_state(scheduled_depart_s),
                                train_type=train_type, service=service or direction)
        if entering is not None:
            train.precedence, train.hold_to_m = entering.precedence, entering.hold_to_m
            if entering.boards_ahead:  # from a tail track: to its first platform, then boards
                train.state, train.retimed = running_to_first_stop(), True
            if entering.stop_times:  # a given train's own dwells and departures
                ids = tuple(st.station_id for st in self._tracks[direction].stations)
                ids += ("",) * (len(self._stops[direction]) - len(ids))
                train.dwells_s, train.not_before_s = scheduled_stops(
                    ids, self._dwells[direction], entering.stop_times)
        self._trains[vehicle_id] = train
        self._supervision.admit(train)

    def retire(self, vehicle_id: str, time_s: float = math.nan) -> None:
        """A train has left the network (at ``time_s``): its record is finished."""
        train = self._trains.pop(vehicle_id)
        train.left_s = time_s
        close_approach(train)
        self._supervision.forget(vehicle_id)
        self.finished.append(train)

    @property
    def active(self) -> int:
        return len(self._trains)

    def live_trains(self) -> tuple[ControlledTrain, ...]:
        """The live records of the trains in the network, by id."""
        return tuple(self._trains[k] for k in sorted(self._trains))

    def train(self, vehicle_id: str) -> ControlledTrain:
        """The live record of a train in the network (KeyError once it has left)."""
        return self._trains[vehicle_id]

    def admits(self, vehicle_id: str, direction: str, scheduled_depart_s: float,
               length_m: float, train_type: int, entering: Sequence[Entering] = (),
               turning: Entering | None = None, replacing: str | None = None) -> bool:
        """Whether the starter signal lets a train be put on the track at its first station
        now: its MA (scheme and interlocking) must lie ahead of its front there.
        ``entering``: the trains of other directions already put on the track this step;
        ``turning``: the train turning back, standing where ``replacing`` (the inbound
        train) stood, whose MA must reach past its route out (``Entering.hold_to_m``)."""
        candidate = turning or Entering(vehicle_id, direction, scheduled_depart_s, length_m,
                                        train_type)
        front_m = self._front_m(candidate)
        others = [t for t in self._trains.values() if t.vehicle_id != replacing]
        trains = [t for t in others if t.direction == direction]
        fronts = np.array([*(t.front_m for t in trains), front_m])
        tails = fronts - np.array([*(t.length_m for t in trains), length_m])
        order = np.argsort(-fronts, kind="stable")
        ma = self._scheme[direction].authorities_m(fronts[order], tails[order])
        clear_to_m = max(front_m, candidate.hold_to_m)
        if float(ma[int(np.flatnonzero(order == len(trains))[0])]) <= clear_to_m + MA_TOLERANCE_M:
            return False
        if self._routes is None:
            return True
        standing = self._standing(candidate)
        return self._routes.admits(
            standing, [self._routed(t, t.front_m, t.speed_mps) for t in others],
            [self._standing(e) for e in entering], replacing is not None)

    def _front_m(self, e: Entering) -> float:
        return self._tracks[e.direction].stations[0].stop_pos_m if e.front_m is None else (
            e.front_m)

    def call_ahead_s(self, train_type: int, direction: str, front_m: float) -> float:
        """How long before a departure standing at ``front_m`` on route ``direction`` is due
        its route is called (RouteAuthority.call_ahead_s; 0 without an interlocking)."""
        if self._routes is None:
            return 0.0
        return self._routes.call_ahead_s(train_type, direction, front_m)

    def order_of(self, train: ControlledTrain) -> Order:
        """The train's place in the interlocking's first come, first served order."""
        return train.precedence or self._order(train.service, train.scheduled_depart_s,
                                               train.vehicle_id)

    def _order(self, direction: str, scheduled_s: float, vehicle_id: str) -> Order:
        service = self._services.get(direction, direction)
        return (-float(self._priorities.get(service, 0)), scheduled_s, vehicle_id)

    def _routed(self, train: ControlledTrain, front_m: float, speed_mps: float) -> RoutedTrain:
        return _routed(train, front_m, speed_mps, self.order_of(train))

    def at_terminal(self) -> list[tuple[ControlledTrain, float]]:
        """The trains standing at a terminal after their last stop, with their arrival times,
        first arrived first."""
        found = []
        for t in self._trains.values():
            last = len(self._stops[t.direction]) - 1
            if t.direction in self._terminal_routes and t.state.station_index == last and (
                    arrivals := [e.time_s for e in t.events if e.station_index == last
                                 and e.kind is EventKind.ARRIVE]):
                found.append((t, arrivals[-1]))
        return sorted(found, key=lambda f: (f[1], f[0].vehicle_id))

    def _standing(self, e: Entering) -> RoutedTrain:
        """A train standing at its first stop (or where it turns back), as the interlocking
        sees it."""
        front_m = self._front_m(e)
        return RoutedTrain(e.vehicle_id, e.direction, e.train_type,
                           e.precedence or self._order(e.direction, e.scheduled_depart_s,
                                                       e.vehicle_id), front_m,
                           front_m - e.length_m, 0.0, e.hold_to_m)

    def step(self, time_s: float) -> None:
        observed = self._port.observe()
        positions = {vid: (t.depart_pos_m + observed[vid][1], observed[vid][0])
                     for vid, t in self._trains.items()}
        limits = self._route_limits_m(positions)
        steps: list[TrainStep] = []
        for direction in self._tracks:
            trains = [t for t in self._trains.values() if t.direction == direction]
            if trains:
                steps += self._direction_steps(direction, trains, positions, limits, time_s)
        commands = self._supervision.command(steps, time_s)
        for s, command in zip(steps, commands, strict=True):
            self._apply(s, command, time_s)
        if self._routes is not None:
            self._routes.check_deadlock(self._held_standing(steps, commands))

    def _held_standing(self, steps: Sequence[TrainStep], commands: Sequence[Command]
                       ) -> dict[str, tuple[frozenset[str], str]]:
        """The trains standing because their MA holds them: whom they wait for, and where."""
        held = {}
        for s, c in zip(steps, commands, strict=True):
            if c.binding and max(c.speed_mps, s.train.speed_mps) < STANDSTILL_MPS:
                where = self._sections.at(s.train.direction, s.ma_m) if self._sections else ""
                held[s.train.vehicle_id] = (s.waits_for, where)
        return held

    def _route_limits_m(self, positions: Mapping[str, tuple[float, float]]
                        ) -> Mapping[str, float]:
        """The interlocking's limit per train (none on a network with nothing to interlock)."""
        if self._routes is None:
            return {}
        return self._routes.limits_m([self._routed(t, *positions[t.vehicle_id])
                                      for t in self._trains.values()])

    def _direction_steps(
        self,
        direction: str,
        trains: list[ControlledTrain],
        positions: Mapping[str, tuple[float, float]],
        limits: Mapping[str, float],
        time_s: float,
    ) -> list[TrainStep]:
        """Check one direction's trains (front-most first) and advance their records."""
        fronts = np.array([positions[t.vehicle_id][0] for t in trains])
        lengths = np.array([t.length_m for t in trains])
        order = np.argsort(-fronts, kind="stable")
        fronts = fronts[order]
        tails = fronts - lengths[order]
        ma = self._scheme[direction].authorities_m(fronts, tails)
        steps = []
        for k, idx in enumerate(order):
            train = trains[idx]
            observed_mps = positions[train.vehicle_id][1]
            if over_curve_at_brake_limit(train, float(fronts[k]), observed_mps, time_s,
                                         self._limits[train.train_type]):
                self.brake_limited_steps += 1
            limit_m = limits.get(train.vehicle_id, math.inf)
            if direction in self._terminal_routes:  # the buffer stop
                limit_m = min(limit_m, self._tracks[direction].length_m)
            today_m = min(float(ma[k]), limit_m)
            ma_m = self._route_set_m(train, float(fronts[k]), today_m, time_s)
            s = self._advance(train, float(fronts[k]), float(tails[k]), observed_mps, ma_m,
                              time_s)
            leader = trains[order[k - 1]].vehicle_id if k > 0 else None
            waits = self._waits_for(train, limit_m, float(ma[k]), leader)
            # held by a route still being set, a train waits for time, not for other trains
            steps.append(replace(s, waits_for=waits if ma_m == today_m else frozenset()))
        return steps

    def _route_set_m(self, train: ControlledTrain, front_m: float, limit_m: float,
                     time_s: float) -> float:
        """The MA: ``limit_m`` cut at the first signal whose route is not set yet (fixed
        block with a route setting time, traci_control.route_setting)."""
        if self._routes is None:
            return limit_m
        return self._routes.route_set_m(train.vehicle_id, train.direction, front_m, limit_m,
                                        time_s)

    def _waits_for(self, train: ControlledTrain, limit_m: float, scheme_ma_m: float,
                   leader: str | None) -> frozenset[str]:
        """Who sets the train's MA: the interlocking's blockers, else the train ahead."""
        if self._routes is not None and limit_m <= scheme_ma_m:
            grant = self._routes.grants.get(train.vehicle_id)
            return grant.waits_for if grant is not None else frozenset()
        return frozenset({leader}) if leader is not None and scheme_ma_m < math.inf else frozenset()

    def _advance(self, train: ControlledTrain, front_m: float, tail_m: float,
                 observed_mps: float, ma_m: float, time_s: float) -> TrainStep:
        """Move the train's record on one step; its situation for the supervision."""
        rules, stops = self._rules, self._stops[train.direction]
        speed_mps = self._supervision.speed_mps(train, observed_mps)
        accel_mps2 = (speed_mps - train.speed_mps) / rules.dt_s
        train.front_m, train.speed_mps = front_m, speed_mps
        train.state, events = advance(train.state, front_m, speed_mps, time_s, rules.dt_s,
                                      stops, rules.stopping,
                                      train.dwells_s or self._dwells[train.direction],
                                      train.direction in self._terminal_routes,
                                      train.not_before_s)
        train.events.extend(events)
        if train.retimed:  # its timetabled departure is when it leaves its first platform
            train.scheduled_depart_s = next(
                (e.time_s for e in events if e.kind is EventKind.DEPART and e.station_index == 0),
                train.scheduled_depart_s)
        line_mps = line_speed_mps(self._tracks[train.direction], front_m, tail_m,
                                  self._types.service_mps2[train.train_type], rules.dt_s)
        stop_m = stop_target_m(train.state, stops, rules.stopping)
        ceiling_mps = line_mps
        if stop_m is not None:
            station = self._stations[train.train_type]
            ceiling_mps = min(line_mps, station.permitted_speed_mps(stop_m - front_m))
        return TrainStep(train, tail_m, accel_mps2, ma_m, ceiling_mps, line_mps, stop_m)

    def held_at_starter(self, direction: str, front_m: float | None = None) -> None:
        """A due train waited this step for its starter signal (its front at its first stop,
        or at ``front_m``)."""
        self._held(direction, self._tracks[direction].stations[0].stop_pos_m
                   if front_m is None else front_m)

    def _held(self, direction: str, pos_m: float) -> None:
        if self._sections is not None:
            section = self._sections.at(direction, pos_m)
            self.held_s[section] = self.held_s.get(section, 0.0) + self._rules.dt_s

    def _apply(self, s: TrainStep, command: Command, time_s: float) -> None:
        train = s.train
        train.ma_m, train.permitted_mps = s.ma_m, command.permitted_mps
        record_margin(train, command.binding, command.margin_m, train.speed_mps, time_s)
        if command.binding:
            self._held(train.direction, s.ma_m)
        if self.trajectories is not None:
            self.trajectories.append((train.vehicle_id, train.service, time_s, train.front_m,
                                      s.tail_m, train.speed_mps, command.shown_mps, s.ma_m))
        self._port.set_speed(train.vehicle_id, min(command.speed_mps, self._traction_mps(s)))

    def _traction_mps(self, s: TrainStep) -> float:
        """The speed its traction reaches in the step (inf: no traction to cap with)."""
        t = s.train
        if self._traction is None:
            return math.inf
        return self._traction.speed_mps(t.train_type, t.direction, s.tail_m, t.front_m,
                                        t.speed_mps)

def _stops_m(track: TrackDatabase, turn_at_m: float | None) -> tuple[float, ...]:
    """Where the route's trains stop: its stations, and beyond the last one the end of a tail
    track where they turn back (a terminal's platform end is its last station)."""
    stops_m = tuple(s.stop_pos_m for s in track.stations)
    if turn_at_m is not None and turn_at_m > stops_m[-1] + STOP_TOLERANCE_M:
        return (*stops_m, turn_at_m)
    return stops_m


def _routed(train: ControlledTrain, front_m: float, speed_mps: float, order: Order
            ) -> RoutedTrain:
    return RoutedTrain(train.vehicle_id, train.direction, train.train_type, order, front_m,
                       front_m - train.length_m, speed_mps, train.hold_to_m)
