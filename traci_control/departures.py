"""The trains a run puts on the track: the timetable's departures, and the routes they run.

A timetable direction is a service; on most networks it runs one route of the same name.  At a
terminal (networks.terminal) a direction's trains take several routes in turn (one per
platform), and the trains of the direction they turn back as have no departures of their own:
traci_control.turnbacks makes those as the trains turn back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from capacity.run.spec import RunSpec, StopTime
from networks.build import BuiltNetwork

__all__ = ["Departure", "run_routes", "timetable"]


@dataclass(frozen=True, slots=True)
class Departure:
    """A train to put on the track: its service (timetable direction), when, which type, the
    route it runs (its service's, or one of several: ``BuiltNetwork.routes_of``) and, for a
    train turning back, where its front stands (None: at the route's first stop)."""

    vehicle_id: str
    direction: str
    time_s: float
    train_type: int = 0  # index into RunSpec.mix (and the vType id, routes.type_id_of)
    route: str = ""  # "": the direction's own route
    front_m: float | None = None
    # a train turning back: the inbound's place in the order, and its route out's end
    precedence: tuple[float, float, str] | None = None
    hold_to_m: float = -math.inf
    boards_ahead: bool = False  # it stands before its first stop (in a tail track)
    stop_times: tuple[StopTime, ...] = ()  # a given train's schedule at its later stops

    @property
    def route_id(self) -> str:
        return self.route or self.direction


def timetable(spec: RunSpec, net: BuiltNetwork | None = None) -> list[Departure]:
    """The departures: the given timetable, or every ``headway_s`` in each direction, each
    shifted by its offset and phase (capacity.run.spec.Timetable.shift_s).  On a network with
    a terminal (``net``), the k-th train of a direction takes the k-th of its routes in turn,
    and the directions worked by the trains turning back there have no departures of their
    own (Simulation makes them as the trains turn back)."""
    t, n_types = spec.timetable, len(spec.mix)
    shift_s = {d: t.shift_s(d) for d in t.directions}
    if t.departures:
        return _given(spec, net)
    turned = frozenset() if net is None else net.turned_back
    return sorted(
        (
            Departure(f"{d}_{k:03d}", d, k * t.headway_s + shift_s[d], k % n_types,
                      _route_of(net, d, k))
            for k in range(t.trains_per_direction)
            for d in t.directions if d not in turned
        ),
        key=lambda dep: (dep.time_s, dep.vehicle_id),
    )


def _given(spec: RunSpec, net: BuiltNetwork | None) -> list[Departure]:
    """The given timetable's trains, each with its id (Timetable.given_ids) and schedule."""
    t = spec.timetable
    ids, count = t.given_ids(), dict[str, int]()
    given = []
    for i in sorted(range(len(t.departures)), key=lambda i: t.departures[i]):
        time_s, direction, train_type = t.departures[i]
        k = count[direction] = count.get(direction, -1) + 1
        stops = t.schedules[i].stops if t.schedules else ()
        given.append(Departure(ids[i], direction, time_s, train_type,
                               _route_of(net, direction, k), stop_times=stops))
    return sorted(given, key=lambda dep: (dep.time_s, dep.vehicle_id))


def _route_of(net: BuiltNetwork | None, direction: str, k: int) -> str:
    routes = (direction,) if net is None else net.routes_of(direction)
    return routes[k % len(routes)]


def run_routes(net: BuiltNetwork, directions: Sequence[str]) -> tuple[str, ...]:
    """The routes the trains of ``directions`` run (their own, or their several), and those
    they leave a terminal by after turning back."""
    routes = [r for d in directions for r in net.routes_of(d)]
    routes += [net.turnbacks[r] for r in routes if r in net.turnbacks]
    return tuple(dict.fromkeys(routes))
