"""Public-transport lines of an OSM import (netconvert ``--ptline-output``) as runnable routes.

netconvert writes each line of an OSM import as a ``<ptLine>``: its route (edge ids) and its
stops (ids of the ``--ptstop-output`` file's trainStops or busStops). Imported lines are seldom
drivable as written: relations are cut at the map's edge, the import leaves ways one-way
against the line, a stop sits on a track the route does not take. ``ptline_route`` turns a
ptLine into a ``LineRoute`` (edge ids and stop ids in running order, for ``line.toml``) by these
rules, all on the sumolib network and for one vehicle class (the ptLine's own by default):

1. Route. A step of the written route the network does not connect is bridged by the shortest
   path (``net.getShortestPath``; a path reversing onto an edge's bidi partner does not count).
   A step no path bridges splits the route, and the line keeps its longest part.
2. Ring. A route back on its first edge is a ring: the lap (every edge once) is cut at the edge
   nearest the middle of the gap between the last stop and the first (entry and exit track).
3. Stops, in the ptLine's order, each after the one before: (a) the stop, if its edge is on the
   route; (b) else the stop by the shortest detour off the route and back (a loop track);
   (c) else a stop of the same name on the route (another platform of the station); (d) else,
   for the first (last) stop, the route extended back to it (on to it); (e) else it is skipped.
   A stop listed twice (a ring's first stop, again at its end) is served once.
4. Entry. With ``entry_m``, the route grows back over the only edge into it until the first
   stop has that much track behind it (a train is inserted standing at its first stop).

``reversed_line`` runs a line the other way over its edges' bidi partners; ``line_through``
routes from an edge through given stops to an edge, for a direction no ptLine gives.
``line_toml`` writes directions as a ``line.toml`` (networks.user).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any, Final

import sumolib

from networks.trackdb import STOP_ELEMENTS

__all__ = [
    "LineRoute",
    "PtLine",
    "Stop",
    "line_through",
    "line_toml",
    "path_between",
    "ptline_route",
    "read_ptlines",
    "read_stops",
    "reversed_line",
    "route_length_m",
]

_REVERSAL_PENALTY_M: Final = 1e9  # sumolib's reversalPenalty: reversing only as a last resort
_IDS_PER_LINE: Final = 4


@dataclass(frozen=True, slots=True)
class PtLine:
    """One ``<ptLine>``: its id, name, vehicle class, written route and stops, and its
    ``line`` (the OSM route's ref, "" if none)."""

    ptline_id: str
    name: str
    vclass: str
    route: tuple[str, ...]
    stops: tuple[str, ...]
    line: str = ""


@dataclass(frozen=True, slots=True)
class Stop:
    """A trainStop or busStop: its station name, edge and stopping point on the lane."""

    stop_id: str
    name: str
    edge_id: str
    end_m: float


@dataclass(frozen=True, slots=True)
class LineRoute:
    """One running direction: edge ids and served stop ids in running order, and its length."""

    route: tuple[str, ...]
    stops: tuple[str, ...]
    length_m: float
    skipped: tuple[str, ...] = ()  # ptLine stops that rule 3 could not place

    def __post_init__(self) -> None:
        if not self.route or len(set(self.route)) != len(self.route):
            raise ValueError(f"a line route needs edges, each once; got {list(self.route)}")


def read_ptlines(path: Path) -> tuple[PtLine, ...]:
    """Every ``<ptLine>`` of a ``--ptline-output`` file, in file order."""
    return tuple(
        PtLine(
            str(line.id),
            str(line.getAttributeSecure("attr_name", "")),  # sumolib renames "name"
            str(line.getAttributeSecure("vClass", "rail")),
            tuple(str(line.getChild("route")[0].edges).split()),
            tuple(str(c.id) for c in line.getChildList() if c.name in STOP_ELEMENTS),
            str(line.getAttributeSecure("line", "")),
        )
        for line in sumolib.xml.parse(str(path), "ptLine")
    )


def read_stops(net: Any, path: Path) -> dict[str, Stop]:
    """trainStops and busStops of an additional file by id (a negative endPos counts back)."""
    stops = {}
    for stop in sumolib.xml.parse(str(path), list(STOP_ELEMENTS)):
        lane = net.getLane(str(stop.lane))
        length_m = float(lane.getLength())
        end_m = float(stop.getAttributeSecure("endPos", length_m))
        name = str(stop.getAttributeSecure("attr_name", stop.id))
        stops[str(stop.id)] = Stop(
            str(stop.id), name, lane.getEdge().getID(), end_m + length_m if end_m < 0 else end_m
        )
    return stops


def route_length_m(net: Any, edges: Iterable[str]) -> float:
    """The length of the edges, end to end (a net without internal lanes: the whole route)."""
    return sum(float(net.getEdge(e).getLength()) for e in edges)


def path_between(net: Any, from_edge: str, to_edge: str, vclass: str) -> tuple[str, ...] | None:
    """Shortest path from one edge to another (both included), None if none without reversing."""
    path, _ = net.getShortestPath(
        net.getEdge(from_edge), net.getEdge(to_edge), vClass=vclass,
        reversalPenalty=_REVERSAL_PENALTY_M,
    )
    if path is None or any(b is a.getBidi() for a, b in pairwise(path)):
        return None
    return tuple(e.getID() for e in path)


def _joined(net: Any, edges: Sequence[str], vclass: str) -> list[list[str]]:
    """Rule 1: the route's drivable parts, each step bridged by the shortest path if it can be."""
    parts = [[edges[0]]]
    for edge in edges[1:]:
        bridge = path_between(net, parts[-1][-1], edge, vclass)
        if bridge is None:
            parts.append([edge])
        else:
            parts[-1].extend(bridge[1:])
    return parts


@dataclass(slots=True)
class _Placing:
    """Rule 3's working state: the route so far and the stops placed on it, in running order."""

    net: Any
    vclass: str
    route: list[str]
    stops: list[Stop] = field(default_factory=list)

    def position(self, stop: Stop) -> tuple[int, float]:
        return self.route.index(stop.edge_id), stop.end_m

    def after(self, stop: Stop) -> bool:
        """``stop`` is on the route beyond the last placed stop."""
        return stop.edge_id in self.route and (
            not self.stops or self.position(stop) > self.position(self.stops[-1]))

    def placed(self, stop: Stop, route: list[str] | None = None) -> bool:
        """Place ``stop``, on ``route`` instead if given (refused if it repeats an edge)."""
        if route is not None:
            if len(set(route)) != len(route):
                return False
            self.route = route
        self.stops.append(stop)
        return True

    def detour(self, stop: Stop) -> bool:
        """Rule 3b: the shortest way off the route at i to the stop and back onto it at j > i."""
        start = self.position(self.stops[-1])[0] if self.stops else 0
        into = {i: path_between(self.net, self.route[i], stop.edge_id, self.vclass)
                for i in range(start, len(self.route) - 1)}
        out_of = {j: path_between(self.net, stop.edge_id, self.route[j], self.vclass)
                  for j in range(start + 1, len(self.route))}
        routes = [[*self.route[:i], *p_in, *p_out[1:], *self.route[j + 1:]]
                  for i, p_in in into.items() for j, p_out in out_of.items()
                  if p_in is not None and p_out is not None and j > i]
        routes = [r for r in routes if len(set(r)) == len(r)]
        return bool(routes) and self.placed(
            stop, min(routes, key=lambda r: route_length_m(self.net, r)))

    def namesake(self, stop: Stop, stops: Mapping[str, Stop]) -> bool:
        """Rule 3c: the nearest stop of the same name on the route beyond the last placed one."""
        ahead = [s for s in stops.values() if s.name == stop.name and self.after(s)]
        return bool(ahead) and self.placed(min(ahead, key=self.position))

    def extend(self, stop: Stop, first: bool, last: bool) -> bool:
        """Rule 3d: the route extended back to the first stop, or on to the last one."""
        if first and not self.stops:
            path = path_between(self.net, stop.edge_id, self.route[0], self.vclass)
            return path is not None and self.placed(stop, [*path[:-1], *self.route])
        if last:
            path = path_between(self.net, self.route[-1], stop.edge_id, self.vclass)
            return path is not None and self.placed(stop, [*self.route, *path[1:]])
        return False


def _placed(
    net: Any, stops: Mapping[str, Stop], route: list[str], wanted: Sequence[str], vclass: str,
    extend: bool,
) -> tuple[list[str], list[Stop], list[str]]:
    """Rule 3: (route, stops placed, stop ids skipped)."""
    state = _Placing(net, vclass, list(route))
    skipped = []
    for k, stop_id in enumerate(wanted):
        stop = stops[stop_id]
        if not ((state.after(stop) and state.placed(stop)) or state.detour(stop)
                or state.namesake(stop, stops)
                or (extend and state.extend(stop, k == 0, k == len(wanted) - 1))):
            skipped.append(stop_id)
    return state.route, state.stops, skipped


def _with_entry(
    net: Any, route: list[str], first: Stop | None, entry_m: float, vclass: str
) -> list[str]:
    """Rule 4: edges prepended while the first stop has less than ``entry_m`` behind it."""
    while first is not None:
        behind_m = route_length_m(net, route[: route.index(first.edge_id)]) + first.end_m
        if behind_m >= entry_m:
            break
        edge = net.getEdge(route[0])
        into = [e.getID() for e in edge.getAllowedIncoming(vclass)
                if e is not edge.getBidi() and e.getID() not in route]
        if len(into) != 1:
            raise ValueError(f"only {behind_m:.0f} m before stop {first.stop_id} and "
                             f"{len(into)} edges into {route[0]}; give the entry by hand")
        route = [into[0], *route]
    return route


def _cut_ring(net: Any, lap: list[str], first: Stop, last: Stop) -> list[str]:
    """Rule 2: the lap rotated to start at the gap edge nearest the gap's middle."""
    starts_m, pos_m = [], 0.0
    for edge in lap:
        starts_m.append(pos_m)
        pos_m += float(net.getEdge(edge).getLength())
    lap_m, i_first, i_last = pos_m, lap.index(first.edge_id), lap.index(last.edge_id)
    last_m = starts_m[i_last] + last.end_m
    gap_m = (starts_m[i_first] + first.end_m - last_m) % lap_m
    gap_edges = [(i_last + 1 + k) % len(lap) for k in range((i_first - i_last - 1) % len(lap) + 1)]
    cut = min(gap_edges, key=lambda i: abs((starts_m[i] - last_m) % lap_m - gap_m / 2.0))
    return lap[cut:] + lap[:cut]


def ptline_route(
    net: Any, stops: Mapping[str, Stop], line: PtLine, vclass: str | None = None,
    *, entry_m: float = 0.0,
) -> LineRoute:
    """A ptLine as a route and its stops by the module docstring's rules."""
    vclass = vclass or line.vclass
    ring = len(line.route) > 1 and line.route[-1] == line.route[0]
    edges = list(line.route[:-1] if ring else line.route)
    parts = _joined(net, [*edges, edges[0]] if ring else edges, vclass)
    if ring:
        if len(parts) > 1:
            raise ValueError(f"ptLine {line.ptline_id}: its ring breaks at {parts[1][0]}")
        edges = parts[0][:-1]
    else:
        edges = max(parts, key=lambda p: route_length_m(net, p))
    wanted = [s for k, s in enumerate(line.stops) if s in stops and s not in line.stops[:k]]
    route, placed, skipped = _placed(net, stops, edges, wanted, vclass, extend=not ring)
    skipped += [s for s in line.stops if s not in stops]
    if ring and placed:
        route = _cut_ring(net, route, placed[0], placed[-1])
    elif entry_m > 0.0:
        route = _with_entry(net, route, placed[0] if placed else None, entry_m, vclass)
    return LineRoute(tuple(route), tuple(s.stop_id for s in placed), route_length_m(net, route),
                     tuple(skipped))


def reversed_line(
    net: Any, stops: Mapping[str, Stop], line: LineRoute, vclass: str
) -> LineRoute:
    """The line the other way over the bidi partners, at the same stations' other platforms."""
    route = []
    for edge_id in reversed(line.route):
        bidi = net.getEdge(edge_id).getBidi()
        if bidi is None:
            raise ValueError(f"edge {edge_id} has no bidi partner: give the other way by hand")
        route.append(bidi.getID())
    if len(_joined(net, route, vclass)) > 1:
        raise ValueError("the reversed route does not connect")
    state = _Placing(net, vclass, route)
    for stop_id in reversed(line.stops):
        state.namesake(stops[stop_id], stops)
    return LineRoute(tuple(route), tuple(s.stop_id for s in state.stops),
                     route_length_m(net, route))


def line_through(
    net: Any, stops: Mapping[str, Stop], first_edge: str, stop_ids: Sequence[str],
    last_edge: str, vclass: str,
) -> LineRoute:
    """The shortest route from ``first_edge`` through the stops' edges in order to ``last_edge``."""
    via = [first_edge, *(stops[s].edge_id for s in stop_ids), last_edge]
    route = [first_edge]
    for edge in via[1:]:
        path = path_between(net, route[-1], edge, vclass)
        if path is None:
            raise ValueError(f"no {vclass} route from {route[-1]} to {edge}")
        route.extend(path[1:])
    return LineRoute(tuple(route), tuple(stop_ids), route_length_m(net, route))


def _toml_ids(key: str, ids: Sequence[str]) -> str:
    """``key = [...]``, a few ids per line (JSON strings are TOML basic strings)."""
    rows = [", ".join(json.dumps(i) for i in ids[k:k + _IDS_PER_LINE])
            for k in range(0, len(ids), _IDS_PER_LINE)]
    if len(rows) <= 1:
        return f"{key} = [{''.join(rows)}]\n"
    return f"{key} = [\n" + "".join(f"    {r},\n" for r in rows) + "]\n"


def line_toml(
    directions: Mapping[str, LineRoute], *, net_file: str, additional_file: str,
    comment: str = "",
) -> str:
    """A ``line.toml`` (networks.user) for the directions, with a leading comment."""
    head = "".join(f"# {row}".rstrip() + "\n" for row in comment.splitlines())
    text = head + f"net_file = {json.dumps(net_file)}\n"
    text += f"additional_file = {json.dumps(additional_file)}\n"
    for name, line in directions.items():
        text += f"\n[directions.{name}]  # {line.length_m / 1000.0:.2f} km\n"
        text += _toml_ids("route", line.route) + _toml_ids("stops", line.stops)
    return text
