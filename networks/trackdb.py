"""Derive the on-board track database of one direction from a built SUMO network.

The SUMO network is the single source of truth: edge and internal-lane lengths (each junction adds
a ~0.1 m internal lane that counts in ``vehicle.getDistance``), lane speeds for the speed limits,
lane shape z for the grades, the ``<trainStop>`` elements of the additional file for the
stations, and the ``rail_signal`` junctions for the signals (at the end of the edge entering
one). Only the direction's edge list comes from ``BuiltNetwork.routes``, and it is checked against
the network's connections.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any, Final

import sumolib

from capacity.track import Station, TrackDatabase
from networks.build import BuiltNetwork

__all__ = ["track_database"]

_SAME_VALUE_TOL: Final = 1e-9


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


def _merged(sections: Sequence[tuple[float, float]]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Drop sections that repeat the previous value or start where the previous one does.

    >>> _merged([(0.0, 1.0), (5.0, 1.0), (7.0, 2.0), (7.0, 3.0)])
    ((0.0, 7.0), (1.0, 3.0))
    """
    starts: list[float] = []
    values: list[float] = []
    for start_m, value in sections:
        if starts and start_m <= starts[-1]:
            values[-1] = value
        elif not values or abs(value - values[-1]) > _SAME_VALUE_TOL:
            starts.append(start_m)
            values.append(value)
    return tuple(starts), tuple(values)


def _grade_sections(pieces: Sequence[_Piece]) -> Iterator[tuple[float, float]]:
    """(start_m, grade_pct) per shape segment; zero-length segments (junctions) are skipped.

    Positions along a shape are scaled to the lane length SUMO uses (the 3D shape length unless
    the edge had an explicit length).
    """
    for p in pieces:
        segments = list(pairwise(p.shape))
        shape_m = sum(math.dist(a, b) for a, b in segments)
        scale = p.length_m / shape_m if shape_m > 0.0 else 0.0
        along_m = 0.0
        for a, b in segments:
            run_m = math.dist(a[:2], b[:2])
            if run_m > 0.0:
                yield p.start_m + along_m * scale, 100.0 * (b[2] - a[2]) / run_m
            along_m += math.dist(a, b)


def _stations(
    add_file: str, sumo_net: Any, start_by_edge_m: dict[str, float]
) -> tuple[Station, ...]:
    """The trainStops on this route, in running order."""
    stations = []
    for stop in sumolib.xml.parse(add_file, "trainStop"):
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
    speed_starts, speeds = _merged([(p.start_m, p.speed_mps) for p in pieces])
    grade_starts, grades = _merged(list(_grade_sections(pieces)) or [(0.0, 0.0)])
    return TrackDatabase(
        direction=direction,
        edges=tuple(p.edge_id for p in normal),
        edge_start_m=tuple(p.start_m for p in normal),
        length_m=pieces[-1].start_m + pieces[-1].length_m,
        speed_starts_m=speed_starts,
        speed_limits_mps=speeds,
        grade_starts_m=(0.0, *grade_starts[1:]),
        grades_pct=grades,
        stations=_stations(
            str(net.additional_file), sumo_net, {p.edge_id: p.start_m for p in normal}
        ),
        internal_edges=tuple(p.edge_id for p in internal),
        internal_start_m=tuple(p.start_m for p in internal),
        signal_positions_m=_signal_positions_m(sumo_net, normal),
    )
