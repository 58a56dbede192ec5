"""Derive the on-board track database of one direction from a built SUMO network.

The SUMO network is the single source of truth: edge and internal-lane lengths (each junction adds
a ~0.1 m internal lane that counts in ``vehicle.getDistance``), lane speeds for the speed limits,
lane shape z for the grades, lane shapes in plan for the curves, the ``<trainStop>`` (or
``<busStop>``) elements of the additional file for the stations, and the ``rail_signal``
junctions for the signals (at the end of the edge entering one). Only the direction's edge list
comes from ``BuiltNetwork.routes``, and it is checked against the network's connections;
``BuiltNetwork.stops``, if it names the direction's stations, must match the stops found on the
route, in order; a station's ``dwell_s`` is its entry in ``BuiltNetwork.stop_dwell_s`` (None: the
timetable's).

Speeds. A junction lane takes the lowest of its own speed and its neighbours' (netconvert gives
it the mean of the two edges'), so a lower limit starts where its edge's junction does.

Grades are rise over horizontal run per shape segment. A lane with an explicit ``length`` (its
length differs from its 3D shape's) has its run scaled by length / 2D shape length: the
corridor generator states chainage lengths, and the offset "down" track on a curve is longer
or shorter in plan than the chainage it covers.

Curves (TTCI PBEA v3.3 F3.4.2, Figure F14): the route's chords (shape segments) in plan, each
with its route positions; the heading change from each chord to the next; consecutive changes
the same way by more than ``MIN_TURN_RAD`` form one curve, from its first to its last turning
point, with radius = that length / the heading turned (exact for the generator's arcs, whose
chords end on the arc). A lone turning point (a kink) is a curve over half the shorter chord
either side of it. A segment with no length along the route or in plan has no heading: in a net
without junction-internal lanes (netconvert ``--no-internal-links``) an edge's last point and
the next edge's first can differ in plan at one route position, and the turn there is the
change from the one edge's last chord to the next edge's first.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any, Final

import sumolib

from capacity.model.track import CurveSection, Station, TrackDatabase
from networks.build import BuiltNetwork

__all__ = ["MIN_TURN_RAD", "STOP_ELEMENTS", "track_database"]

_SAME_VALUE_TOL: Final = 1e-9
_GRADE_TOL_PCT: Final = 1e-4  # z has 6 decimals: 2e-6 m over a 10 m chord is 2e-5 %
_EXPLICIT_LENGTH_TOL_M: Final = 1e-3  # lane length vs 3D shape length (6-decimal coordinates)
_SAME_POINT_M: Final = 1e-6
MIN_TURN_RAD: Final = 1e-5  # a shape point turning less is on tangent track (6-decimal coordinates)
STOP_ELEMENTS: Final = ("trainStop", "busStop")  # the stops a station can be


@dataclass(frozen=True, slots=True)
class _Piece:
    """One lane the route runs over, at the route position where it begins."""

    edge_id: str
    start_m: float
    length_m: float
    speed_mps: float
    shape: tuple[tuple[float, float, float], ...]

    @property
    def internal(self) -> bool:
        return self.edge_id.startswith(":")

    @property
    def shape_m(self) -> float:
        """3D length of the shape (SUMO maps lane positions onto it linearly)."""
        return sum(math.dist(a, b) for a, b in pairwise(self.shape))

    @property
    def run_scale(self) -> float:
        """Horizontal metres of route per metre of shape in plan (1 unless length is explicit)."""
        plan_m = sum(math.dist(a[:2], b[:2]) for a, b in pairwise(self.shape))
        if plan_m <= 0.0 or abs(self.length_m - self.shape_m) <= _EXPLICIT_LENGTH_TOL_M:
            return 1.0
        return self.length_m / plan_m

    def points(self) -> Iterator[tuple[float, tuple[float, float, float]]]:
        """(route position, shape point) of every shape point."""
        shape_m = self.shape_m
        scale = self.length_m / shape_m if shape_m > 0.0 else 0.0
        along_m = 0.0
        for k, point in enumerate(self.shape):
            if k:
                along_m += math.dist(self.shape[k - 1], point)
            yield self.start_m + along_m * scale, point


def _only_lane(sumo_net: Any, edge_id: str) -> Any:
    """The single lane of a route edge (these corridors have one track per direction)."""
    if not sumo_net.hasEdge(edge_id):
        raise ValueError(f"edge {edge_id!r} is not in the network")
    lanes = sumo_net.getEdge(edge_id).getLanes()
    if len(lanes) != 1:
        raise ValueError(f"edge {edge_id!r} has {len(lanes)} lanes; expected one")
    return lanes[0]


def _via_lanes(sumo_net: Any, from_lane: Any, to_edge_id: str) -> Iterator[Any]:
    """Internal lanes between ``from_lane`` and ``to_edge_id``, following chained via lanes."""
    lane = from_lane
    while True:
        conns = [c for c in lane.getOutgoing() if c.getTo().getID() == to_edge_id]
        if not conns:
            raise ValueError(f"no connection from {lane.getID()} to edge {to_edge_id!r}")
        via = conns[0].getViaLaneID()
        if not via:
            return
        lane = sumo_net.getLane(via)
        yield lane


def _piece(lane: Any, start_m: float) -> _Piece:
    shape = tuple((float(x), float(y), float(z)) for x, y, z in lane.getShape3D())
    return _Piece(
        lane.getEdge().getID(), start_m, float(lane.getLength()), float(lane.getSpeed()), shape
    )


def _pieces(sumo_net: Any, route: Sequence[str]) -> list[_Piece]:
    """Route and internal lanes in running order with their start positions."""
    pieces: list[_Piece] = []
    pos_m = 0.0
    for k, edge_id in enumerate(route):
        lane = _only_lane(sumo_net, edge_id)
        pieces.append(_piece(lane, pos_m))
        pos_m += pieces[-1].length_m
        if k + 1 < len(route):
            for via in _via_lanes(sumo_net, lane, route[k + 1]):
                pieces.append(_piece(via, pos_m))
                pos_m += pieces[-1].length_m
    return pieces


def _merged(
    sections: Sequence[tuple[float, float]], tol: float = _SAME_VALUE_TOL
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Drop sections that repeat the previous value (within ``tol``) or start where it does.

    >>> _merged([(0.0, 1.0), (5.0, 1.0), (7.0, 2.0), (7.0, 3.0)])
    ((0.0, 7.0), (1.0, 3.0))
    """
    starts: list[float] = []
    values: list[float] = []
    for start_m, value in sections:
        if starts and start_m <= starts[-1]:
            values[-1] = value
        elif not values or abs(value - values[-1]) > tol:
            starts.append(start_m)
            values.append(value)
    return tuple(starts), tuple(values)


def _grade_sections(pieces: Sequence[_Piece]) -> Iterator[tuple[float, float]]:
    """(start_m, grade_pct) per shape segment; zero-length segments (junctions) are skipped.

    Positions along a shape are scaled to the lane length SUMO uses (the 3D shape length unless
    the edge had an explicit length); runs as the module docstring says.
    """
    for p in pieces:
        run_scale = p.run_scale
        for (pos_m, a), (_, b) in pairwise(p.points()):
            run_m = math.dist(a[:2], b[:2]) * run_scale
            if run_m > 0.0:
                yield pos_m, 100.0 * (b[2] - a[2]) / run_m


def _speed_sections(pieces: Sequence[_Piece]) -> list[tuple[float, float]]:
    """(start_m, speed_mps) per piece; a junction lane takes the lowest of it and its neighbours."""
    sections = []
    for k, p in enumerate(pieces):
        near = pieces[max(k - 1, 0) : k + 2] if p.internal else [p]
        sections.append((p.start_m, min(q.speed_mps for q in near)))
    return sections


@dataclass(frozen=True, slots=True)
class _Chord:
    """A shape segment with extent both along the route and in plan, and its heading."""

    start_m: float
    end_m: float
    heading_rad: float


def _chords(pieces: Sequence[_Piece]) -> list[_Chord]:
    """The route's chords in running order. A segment without extent in plan (a junction lane
    on the node point) or along the route (the gap across a junction without internal lanes)
    has no heading of its own and is left out: the turn there is between its neighbours."""
    chords = []
    for p in pieces:
        for (a_m, a), (b_m, b) in pairwise(p.points()):
            if b_m - a_m > _SAME_POINT_M and math.dist(a[:2], b[:2]) > _SAME_POINT_M:
                chords.append(_Chord(a_m, b_m, math.atan2(b[1] - a[1], b[0] - a[0])))
    return chords


def _turn_rad(before: _Chord, after: _Chord) -> float:
    """Heading change from one chord to the next (+ left), wrapped to [-pi, pi)."""
    return (after.heading_rad - before.heading_rad + math.pi) % (2.0 * math.pi) - math.pi


def _curve_sections(pieces: Sequence[_Piece]) -> tuple[CurveSection, ...]:
    """Curves of the route (module docstring); ``turns[k]`` is between chords k and k + 1."""
    chords = _chords(pieces)
    turns = [_turn_rad(a, b) for a, b in pairwise(chords)]
    curves: list[CurveSection] = []
    i = 0
    while i < len(turns):
        if abs(turns[i]) <= MIN_TURN_RAD:
            i += 1
            continue
        j = i
        while (
            j + 1 < len(turns) and abs(turns[j + 1]) > MIN_TURN_RAD and turns[j + 1] * turns[i] > 0
        ):
            j += 1
        start_m, end_m = chords[i + 1].start_m, chords[j].end_m
        if j == i:  # a kink: over half the shorter chord either side of it
            before, after = chords[i], chords[i + 1]
            half_m = min(before.end_m - before.start_m, after.end_m - after.start_m) / 2.0
            start_m, end_m = before.end_m - half_m, after.start_m + half_m
        turned_rad = sum(abs(t) for t in turns[i : j + 1])
        curves.append(CurveSection(start_m, end_m, radius_m=(end_m - start_m) / turned_rad))
        i = j + 1
    return tuple(curves)


def _served(stations: tuple[Station, ...], stops: tuple[str, ...] | None) -> tuple[Station, ...]:
    """The stations named by ``stops`` (all if None); they must be on the route, in order."""
    if stops is None:
        return stations
    by_id = {s.station_id: s for s in stations}
    missing = [s for s in stops if s not in by_id]
    if missing:
        raise ValueError(f"trainStops {missing} are not on the route")
    served = tuple(by_id[s] for s in stops)
    if list(served) != sorted(served, key=lambda s: s.stop_pos_m):
        raise ValueError(f"trainStops {list(stops)} are not in running order")
    return served


def _stations(
    add_file: str, sumo_net: Any, start_by_edge_m: dict[str, float], dwell_s: dict[str, float]
) -> tuple[Station, ...]:
    """The stops on this route (trainStops, or busStops: older netconvert OSM imports write rail
    stations as those), in running order, with their own dwell if they have one."""
    stations = []
    for stop in sumolib.xml.parse(add_file, list(STOP_ELEMENTS)):
        lane = sumo_net.getLane(stop.getAttribute("lane"))
        edge_id = lane.getEdge().getID()
        if edge_id not in start_by_edge_m:
            continue
        length_m = float(lane.getLength())
        start_m = _lane_pos(stop.getAttributeSecure("startPos"), 0.0, length_m)
        end_m = _lane_pos(stop.getAttributeSecure("endPos"), length_m, length_m)
        stop_id = str(stop.getAttribute("id"))
        name = stop.getAttributeSecure("attr_name")  # sumolib renames "name", a reserved field
        stations.append(
            Station(
                stop_id,
                str(name or stop_id),
                stop_pos_m=start_by_edge_m[edge_id] + end_m,
                platform_start_m=start_by_edge_m[edge_id] + start_m,
                dwell_s=dwell_s.get(stop_id),
            )
        )
    return tuple(sorted(stations, key=lambda s: s.stop_pos_m))


def _signal_positions_m(sumo_net: Any, normal: Sequence[_Piece]) -> tuple[float, ...]:
    """End of every route edge whose to-node is a ``rail_signal`` junction, in running order."""
    return tuple(
        p.start_m + p.length_m
        for p in normal
        if sumo_net.getEdge(p.edge_id).getToNode().getType() == "rail_signal"
    )


def _lane_pos(text: str | None, default_m: float, length_m: float) -> float:
    """A SUMO stop position attribute; negative values count from the lane end."""
    pos_m = default_m if text is None else float(text)
    return length_m + pos_m if pos_m < 0.0 else pos_m


def track_database(net: BuiltNetwork, direction: str) -> TrackDatabase:
    """Track database of ``direction`` ("up" or "down") read from the built network files."""
    if direction not in net.routes:
        raise ValueError(f"unknown direction {direction!r}; have {sorted(net.routes)}")
    sumo_net = sumolib.net.readNet(str(net.net_file), withInternal=True)
    pieces = _pieces(sumo_net, net.routes[direction])
    normal = [p for p in pieces if not p.internal]
    internal = [p for p in pieces if p.internal]
    speed_starts, speeds = _merged(_speed_sections(pieces))
    grade_starts, grades = _merged(list(_grade_sections(pieces)) or [(0.0, 0.0)], _GRADE_TOL_PCT)
    starts_m = {p.edge_id: p.start_m for p in normal}
    stations = _stations(str(net.additional_file), sumo_net, starts_m, net.stop_dwell_s)
    return TrackDatabase(
        direction=direction,
        edges=tuple(p.edge_id for p in normal),
        edge_start_m=tuple(p.start_m for p in normal),
        length_m=pieces[-1].start_m + pieces[-1].length_m,
        speed_starts_m=speed_starts,
        speed_limits_mps=speeds,
        grade_starts_m=(0.0, *grade_starts[1:]),
        grades_pct=grades,
        stations=_served(stations, net.stops.get(direction)),
        internal_edges=tuple(p.edge_id for p in internal),
        internal_start_m=tuple(p.start_m for p in internal),
        signal_positions_m=_signal_positions_m(sumo_net, normal),
        curvature_sections=_curve_sections(pieces),
    )
