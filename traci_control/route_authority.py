"""The interlocking's limit on every train's movement authority, step by step.

The controller's trains live on their direction's route (route positions, as the track
database counts them); the interlocking (traci_control.interlocking) walks the same routes on the
network's track graph.  Each step every train is given to it in timetable order (scheduled
departure, then id: first come, first served) with the track it must hold ahead of its front:

    horizon = reach(v_ahead) + 2 v_ahead dt + HOLD_MARGIN_M
    v_ahead = min(v + 2 a_max dt, max(v, v_top))

where ``reach`` is the distance its own on-board model needs to a limit at that speed
(capacity.braking.reach) and ``v_top`` the highest speed its supervision lets it reach (the
line's top speed plus the speed tolerance; PTC freight, whose engineer may run over the
limit: the vType's top speed): whatever the interlocking refuses beyond its horizon, the train
can stop for with its own curve, even after accelerating for two steps.  The train's MA is
the lower of the signalling scheme's (following on the same route) and the interlocking's
limit (opposing trains, direction locks on single track, conflicting movements at junctions,
another route's train ahead).

A network without shared track or conflicting movements (the generated double-track line) has
nothing to interlock: :meth:`RouteAuthority.of` returns None and the controller runs as before,
unless fixed block has a route setting time: a signal's route then takes that long to set
(traci_control.route_setting, :meth:`RouteAuthority.route_set_m`), on any network.
A deadlock among standing trains -- each held by the trains the interlocking names, or by the
train ahead for the signalling scheme -- ends the run (capacity.core.errors.OperationalFailure)
naming the trains and sections: its headway fails.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Final

from capacity.braking.reach import ReachTable
from capacity.core.errors import OperationalFailure
from capacity.model.track import TrackDatabase
from capacity.model.track_graph import RoutePiece, TrackGraph
from traci_control.interlocking import (
    ON_PIECE_M,
    Deadlock,
    Grant,
    Interlocking,
    InterlockingState,
    Release,
    TrainOnRoute,
    wait_cycle,
)
from traci_control.route_setting import RouteSetting, TrainRoutes
from traci_control.trains import STANDSTILL_MPS

HOLD_MARGIN_M: Final = 10.0
#: A train refused the track beyond a junction stops this far short of it, clear of the
#: other tracks (the fouling point; the generator's turnouts are 50 m long).
FOULING_CLEARANCE_M: Final = 50.0
_ROUTE_POSITION_TOL_M: Final = 1e-3


#: A train's place in the interlocking's order: its service's priority (negated: higher
#: first), its scheduled departure, its id.
Order = tuple[float, float, str]


@dataclass(frozen=True, slots=True)
class RoutedTrain:
    """A train as the interlocking sees it this step."""

    vehicle_id: str
    direction: str
    train_type: int
    order: Order  # (-priority, scheduled departure s, id): first come, first served
    front_m: float
    tail_m: float
    speed_mps: float
    hold_to_m: float = -math.inf  # it holds its route at least this far (a route set out)


@dataclass(slots=True)
class RouteAuthority:
    """The interlocking of one run, the directions' routes on its graph, each type's reach."""

    interlocking: Interlocking
    pieces: Mapping[str, tuple[RoutePiece, ...]]
    reaches: Sequence[ReachTable]
    accel_mps2: Sequence[float]
    top_mps: float
    dt_s: float
    state: InterlockingState = field(default_factory=InterlockingState)
    grants: Mapping[str, Grant] = field(default_factory=dict)  # this step's, by train
    setting: RouteSetting | None = None  # fixed block with a route setting time
    # by train and route (a train turning back is on another route, its signals another's)
    routes_set: dict[tuple[str, str], TrainRoutes] = field(default_factory=dict)

    @classmethod
    def of(cls, graph: TrackGraph, tracks: Mapping[str, TrackDatabase],
           reaches: Sequence[ReachTable], accel_mps2: Sequence[float], top_mps: float,
           dt_s: float, moving_block: bool = True, route_setting_s: float = 0.0,
           release: Release = Release.SECTIONAL, terminal_routes: frozenset[str] = frozenset()
           ) -> RouteAuthority | None:
        """The run's route authority; None where the graph has nothing to interlock and no
        route takes time to set.  ``moving_block``: a train follows another route's train to its
        tail, not its block; ``route_setting_s`` and ``release``: fixed block's routes (the
        signals are each direction's ``signal_positions_m``); ``terminal_routes``: the routes
        ending at a terminal's buffer stop, whose last single-track run is a stub."""
        signals_m = {d: t.signal_positions_m for d, t in tracks.items()}
        interlocking = Interlocking(graph, FOULING_CLEARANCE_M, moving_block, release, signals_m)
        if terminal_routes:
            interlocking = replace(interlocking, stubs=_stubs(interlocking, graph, [
                tracks[r].edges[-1] for r in terminal_routes]))
        if not (interlocking.runs or graph.conflicts or route_setting_s > 0.0):
            return None
        pieces = {d: graph.route(t.edges) for d, t in tracks.items()}
        for d, t in tracks.items():
            _check_positions(d, pieces[d], t)
        setting = RouteSetting(route_setting_s) if route_setting_s > 0.0 else None
        return cls(interlocking, pieces, reaches, accel_mps2, top_mps, dt_s, setting=setting)

    def limits_m(self, trains: Sequence[RoutedTrain]) -> dict[str, float]:
        """Every train's limit (inf: none); the state moves on.  Deadlock: SafetyViolation."""
        try:
            self.state, self.grants = self.interlocking.step(self.state, self._on_route(trains))
        except Deadlock as exc:
            raise OperationalFailure(str(exc)) from None
        self.routes_set = {k: self.routes_set.get(k, TrainRoutes())
                           for k in ((t.vehicle_id, t.direction) for t in trains)}
        return {k: g.limit_m for k, g in self.grants.items()}

    def route_set_m(self, vehicle_id: str, direction: str, front_m: float, limit_m: float,
                    time_s: float) -> float:
        """A train's MA from ``limit_m`` (the scheme's and the interlocking's, the lower),
        cut at the first signal ahead whose route is not set yet (traci_control.route_setting;
        ``limit_m`` itself without a route setting time).  Call once per train and step, after
        :meth:`limits_m`."""
        if self.setting is None:
            return limit_m
        key, signals_m = (vehicle_id, direction), self.interlocking.signals_m[direction]
        self.routes_set[key], ma_m = self.setting.step(
            self.routes_set.get(key, TrainRoutes()), signals_m, front_m, limit_m, time_s)
        return ma_m

    def check_deadlock(self, held: Mapping[str, tuple[frozenset[str], str]]) -> None:
        """Fail on a cycle among trains held at a standstill, each by the trains it waits for
        (the interlocking's, or the train ahead for the signalling scheme) on a section."""
        cycle = wait_cycle({k: sorted(w & held.keys()) for k, (w, _) in held.items()})
        if cycle:
            raise OperationalFailure(str(Deadlock(cycle, sorted({held[k][1] for k in cycle}))))

    def admits(self, candidate: RoutedTrain, trains: Sequence[RoutedTrain],
               entering: Sequence[RoutedTrain] = (), replacing: bool = False) -> bool:
        """Whether a train may be put on the track at its position now (the state is kept):
        nothing another train holds or a lock the other way covers is under it, and its walk
        ahead is not refused before its front.  ``entering``: trains put on the track this
        step, not in ``trains`` yet (they count as standing at their first stops);
        ``replacing``: the candidate takes the place of a train left out of ``trains`` (one
        turning back, whose place in the order it has): it walks among the others, first
        come first served, and what it stands on must not go to another train."""
        try:
            state = self.state
            if entering and not replacing:
                state, _ = self.interlocking.step(state, self._on_route([*trains, *entering]))
            after, grants = self.interlocking.step(
                self.state, self._on_route([*trains, *entering, candidate]))
        except Deadlock:
            return False
        under = [p for p in self.pieces[candidate.direction]
                 if p.end_m > candidate.tail_m and p.start_m < candidate.front_m]
        if self.interlocking.refuses(after if replacing else state, candidate.vehicle_id, under):
            return False
        return grants[candidate.vehicle_id].limit_m > max(candidate.front_m, candidate.hold_to_m)

    def _on_route(self, trains: Sequence[RoutedTrain]) -> list[TrainOnRoute]:
        return [TrainOnRoute(t.vehicle_id, self.pieces[t.direction], t.front_m, t.tail_m,
                             self._horizon_m(t), t.speed_mps < STANDSTILL_MPS, t.direction)
                for t in sorted(trains, key=lambda t: t.order)]

    def _horizon_m(self, t: RoutedTrain) -> float:
        """How far ahead the train must hold its track; never short of last step's limit,
        so a limit once given stands until the track beyond it is granted (an MA does not
        come back once it has been given, whatever the train's speed)."""
        horizon_m = max(self._moving_horizon_m(t.train_type, t.speed_mps),
                        t.hold_to_m - t.front_m)
        previous = self.grants.get(t.vehicle_id)
        if previous is not None and previous.limit_m < math.inf:
            horizon_m = max(horizon_m, previous.limit_m - t.front_m + HOLD_MARGIN_M)
        return horizon_m

    def _moving_horizon_m(self, train_type: int, speed_mps: float) -> float:
        """The module docstring's horizon of a train of ``train_type`` at ``speed_mps``."""
        ahead_mps = min(speed_mps + 2.0 * self.accel_mps2[train_type] * self.dt_s,
                        max(speed_mps, self.top_mps))
        reach_m = self.reaches[train_type].reach_m(ahead_mps)
        return reach_m + 2.0 * ahead_mps * self.dt_s + HOLD_MARGIN_M

    def call_ahead_s(self, train_type: int, route: str, front_m: float) -> float:
        """How long before it is due out a departure of ``train_type`` standing at ``front_m``
        on ``route`` calls its route (traci_control.simulation: a turnback): as long as a
        train at the top speed takes the track before it reaches a point (its horizon over its
        speed), less the time it takes from a standstill to draw up to its first stopping point
        (sqrt(2 d / a): its starter, or the fouling point of the junction ahead); so that the
        departure and a train arriving at the top speed claim in the order they are due
        there."""
        lead_s = self._moving_horizon_m(train_type, self.top_mps) / self.top_mps
        stops_m = self.interlocking.stopping_points_m(route, self.pieces[route])
        to_go_m = next((x for x in stops_m if x > front_m + ON_PIECE_M), front_m) - front_m
        draw_s = math.sqrt(2.0 * to_go_m / self.accel_mps2[train_type])
        return max(lead_s - draw_s, 0.0)

def _stubs(interlocking: Interlocking, graph: TrackGraph, last_edges: Sequence[str]
           ) -> frozenset[str]:
    """The sections of the single-track runs the routes' last edges lie on."""
    ends = {graph.section_of(e).id for e in last_edges}
    return frozenset(s for run in interlocking.runs if run & ends for s in run)


def _check_positions(direction: str, pieces: Sequence[RoutePiece], track: TrackDatabase) -> None:
    """The graph's route positions are the track database's (both count SUMO's way)."""
    for piece in pieces:
        expected_m = track.route_position_m(piece.edge, 0.0)
        if abs(expected_m - piece.start_m) > _ROUTE_POSITION_TOL_M:
            raise ValueError(f"direction {direction}: edge {piece.edge} starts at "
                             f"{piece.start_m:.3f} m on the track graph, {expected_m:.3f} m "
                             f"in the track database")


@dataclass(frozen=True, slots=True)
class RouteSections:
    """Which physical section each route position of each direction lies on."""

    starts_m: Mapping[str, tuple[float, ...]]
    sections: Mapping[str, tuple[str, ...]]

    @classmethod
    def of(cls, graph: TrackGraph, tracks: Mapping[str, TrackDatabase]) -> RouteSections:
        pieces = {d: graph.route(t.edges) for d, t in tracks.items()}
        return cls({d: tuple(p.start_m for p in ps) for d, ps in pieces.items()},
                   {d: tuple(p.section for p in ps) for d, ps in pieces.items()})

    def at(self, direction: str, pos_m: float) -> str:
        """The section at ``pos_m`` (a piece's start belongs to that piece; beyond the route's
        end, its last section)."""
        starts = self.starts_m[direction]
        return self.sections[direction][max(bisect_right(starts, pos_m) - 1, 0)]
