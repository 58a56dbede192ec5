"""Plain-XML generator for a double-track corridor (``networks.corridor.CorridorSpec``).

Layout. "up" runs with chainage increasing, "down" with it decreasing ``track_spacing_m`` to the
left of "up" (right-hand running); the two tracks share no edge or node. On straight track
chainage is the x coordinate ("up" on y = 0, "down" on y = track_spacing_m); ``curves`` bend both
tracks and move everything beyond them (``networks.geometry``). Edge ids follow the running
order: ``<dir>_00`` is the entry track up to the direction's first station, ``<dir>_01`` ..
``<dir>_15`` leave its 1st .. 15th station, ``<dir>_exit`` leaves the last one. Each station has
one ``<trainStop>`` per direction on the edge ending at it. Node z gives the elevation (flat
unless ``elevation_profile_m`` or ``gradients`` say otherwise); elevation breaks and arc points
are shape points of the edges.

Sections. The ends of speed sections and curves split their edge with a ``priority`` node
``<major>_cut<k>`` (like a signal, below); an edge's speed is its section's, else the MAS. With
``gradients`` or ``curves`` every edge states the chainage it spans as its ``length`` (its 3D
shape differs: arcs are chords, the offset "down" arc is shorter or longer, grades are longer,
coordinates beyond a curve are rounded), so SUMO's route lengths are chainage plus the 0.1 m
junction lanes; ``networks.build`` then also builds minimal junction shapes, so no edge is cut
back at a bend. A corridor with only ``elevation_profile_m`` keeps SUMO's 3D shape lengths, as it
did before those fields existed.

Signals. Both directions get the same signals, by distance in the running direction from their
first station's stopping point (the station node): the starter at ``STARTER_SIGNAL_OFFSET_M``, then
one every ``block_length_m`` strictly before the far end node, or one at the starter position plus
each of ``signal_offsets_m`` (0 is the starter itself). A signal is a ``rail_signal`` node splitting
its edge; the pieces after it are named ``<edge>b1``, ``<edge>b2``... A signal within 1e-6 m of a
station node makes that node the ``rail_signal``; one that close to an elevation break stands on
it. Station nodes are otherwise ``priority`` nodes. The grid is laid in chainage: SUMO's route
positions add a ~0.1 m internal lane at every junction (``networks.trackdb`` reads the signals'
route positions back from the built network).

>>> spec = CorridorSpec(name="tiny", line_length_m=2000.0, n_stations=3, station_spacing_m=1000.0)
>>> nodes, edges, routes = corridor_layout(spec)
>>> routes["up"]
('up_00', 'up_01', 'up_02', 'up_exit')
>>> routes["down"][0], edges[4].from_node, edges[4].to_node
('down_00', 'down_entry', 'down_st03')
>>> slow = dataclasses.replace(spec, speed_limits=((500.0, 700.0, 10.0),))
>>> corridor_layout(slow)[2]["up"][:5]
('up_00', 'up_01', 'up_01b1', 'up_01b2', 'up_02')
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Final
from xml.sax.saxutils import quoteattr

from networks.corridor import DIRECTIONS, STARTER_SIGNAL_OFFSET_M, CorridorSpec
from networks.geometry import CHAINAGE_TOL_M, Alignment

__all__ = [
    "DIRECTIONS",
    "STARTER_SIGNAL_OFFSET_M",
    "CorridorSpec",
    "PlainEdge",
    "PlainNode",
    "PlainXml",
    "corridor_layout",
    "plain_xml_texts",
    "write_plain_xml",
]

_CHAINAGE_TOL_M: Final = CHAINAGE_TOL_M


@dataclass(frozen=True, slots=True)
class PlainNode:
    """One node of the plain XML at a chainage (x = chainage on straight track)."""

    node_id: str
    x_m: float
    y_m: float
    z_m: float
    node_type: str
    chainage_m: float


@dataclass(frozen=True, slots=True)
class PlainEdge:
    """One edge; ``inner_chainages_m`` are its shape points strictly inside it (elevation breaks
    and arc points, running order), ``inner_points`` their (x, y, z).

    ``station_number`` is the (geographic) number of the station the edge ends at, if any;
    ``span_m`` is the chainage it covers.
    """

    edge_id: str
    from_node: str
    to_node: str
    inner_chainages_m: tuple[float, ...]
    station_number: int | None
    speed_mps: float
    span_m: float
    inner_points: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True, slots=True)
class PlainXml:
    """The written files and each direction's route (edge ids in running order)."""

    nod_file: Path
    edg_file: Path
    add_file: Path
    routes: dict[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class _Major:
    """A node bounding a section that may be split into blocks: a track end or a station."""

    node: PlainNode
    edge_id: str  # the edge leaving it ("" at the far end)
    station_number: int | None


@dataclass(frozen=True, slots=True)
class _Track:
    """One direction's track: the spec, the plan and the offset from the reference line."""

    spec: CorridorSpec
    plan: Alignment
    direction: str

    @property
    def sign(self) -> float:
        return 1.0 if self.direction == "up" else -1.0

    def point(self, chainage_m: float) -> tuple[float, float, float]:
        offset_m = 0.0 if self.direction == "up" else self.spec.track_spacing_m
        x_m, y_m = self.plan.point_m(chainage_m, offset_m)
        return x_m, y_m, self.spec.elevation_m(chainage_m)

    def node(self, node_id: str, chainage_m: float, kind: str) -> PlainNode:
        return PlainNode(node_id, *self.point(chainage_m), kind, chainage_m)


def _signal_chainages_m(t: _Track) -> list[float]:
    """Chainages of the direction's signals in running order (snapped onto elevation breaks)."""
    spec = t.spec
    first_m = spec.station_chainage_m(1 if t.direction == "up" else spec.n_stations)
    breaks_m = [c for c, _ in spec.elevation_points_m]
    chainages_m = []
    for dist_m in spec.signal_distances_m(t.direction):
        x_m = first_m + t.sign * dist_m
        chainages_m.append(next((c for c in breaks_m if abs(c - x_m) <= _CHAINAGE_TOL_M), x_m))
    return chainages_m


def _majors(t: _Track, signals_m: list[float]) -> list[_Major]:
    """Entry node, stations in running order (rail_signal if a signal is there), far end."""
    spec, d, n_stations = t.spec, t.direction, t.spec.n_stations
    numbers = list(range(1, n_stations + 1) if d == "up" else range(n_stations, 0, -1))
    first, last = spec.station_chainage_m(numbers[0]), spec.station_chainage_m(numbers[-1])
    entry = t.node(f"{d}_entry", first - t.sign * spec.entry_track_m, "dead_end")
    majors = [_Major(entry, f"{d}_00", None)]
    for i, n in enumerate(numbers, start=1):
        x_m = spec.station_chainage_m(n)
        signal = any(abs(s - x_m) <= _CHAINAGE_TOL_M for s in signals_m)
        node = t.node(f"{d}_st{n:02d}", x_m, "rail_signal" if signal else "priority")
        majors.append(_Major(node, f"{d}_{i:02d}" if i < len(numbers) else f"{d}_exit", n))
    end = t.node(f"{d}_end", last + t.sign * spec.exit_track_m, "dead_end")
    return [*majors, _Major(end, "", None)]


def _section(
    t: _Track, major: _Major, following: _Major, signals_m: list[float]
) -> tuple[list[PlainNode], list[PlainEdge]]:
    """Signal and cut nodes strictly inside one section and its edges, in running order."""
    a, b = major.node, following.node

    def inside(x_m: float) -> bool:
        after_a_m, before_b_m = t.sign * (x_m - a.chainage_m), t.sign * (b.chainage_m - x_m)
        return after_a_m > _CHAINAGE_TOL_M and before_b_m > _CHAINAGE_TOL_M

    sig_m = [x for x in signals_m if inside(x)]
    cut_m = [
        x
        for x in sorted(t.spec.cut_chainages_m(), key=lambda c: t.sign * c)
        if inside(x) and all(abs(x - s) > _CHAINAGE_TOL_M for s in sig_m)
    ]
    inner = sorted(
        [t.node(f"{a.node_id}_sig{k}", x, "rail_signal") for k, x in enumerate(sig_m, start=1)]
        + [t.node(f"{a.node_id}_cut{k}", x, "priority") for k, x in enumerate(cut_m, start=1)],
        key=lambda n: t.sign * n.chainage_m,
    )
    edges = [
        _edge(t, major.edge_id + (f"b{k}" if k else ""), start, end)
        for k, (start, end) in enumerate(pairwise([a, *inner, b]))
    ]
    if following.station_number is not None:
        edges[-1] = dataclasses.replace(edges[-1], station_number=following.station_number)
    return inner, edges


def _edge(t: _Track, edge_id: str, start: PlainNode, end: PlainNode) -> PlainEdge:
    """The edge between two nodes, with its shape points and line speed."""
    from_m, to_m = start.chainage_m, end.chainage_m
    lo, hi = sorted((from_m, to_m))
    breaks_m = [
        c for c, _ in t.spec.elevation_points_m if lo + _CHAINAGE_TOL_M < c < hi - _CHAINAGE_TOL_M
    ]
    inner_m: list[float] = []
    for c in sorted({*breaks_m, *t.plan.arc_points_m(lo, hi)}, key=lambda c: t.sign * c):
        if not inner_m or abs(c - inner_m[-1]) > _CHAINAGE_TOL_M:
            inner_m.append(c)
    speed_mps = t.spec.speed_mps((from_m + to_m) / 2.0)
    points = tuple(t.point(c) for c in inner_m)
    return PlainEdge(
        edge_id, start.node_id, end.node_id, tuple(inner_m), None, speed_mps, hi - lo, points
    )


def _direction_layout(
    spec: CorridorSpec, plan: Alignment, direction: str
) -> tuple[list[PlainNode], list[PlainEdge], tuple[str, ...]]:
    """Nodes, edges and route of one direction."""
    t = _Track(spec, plan, direction)
    signals_m = _signal_chainages_m(t)
    majors = _majors(t, signals_m)
    nodes: list[PlainNode] = []
    edges: list[PlainEdge] = []
    for major, following in pairwise(majors):
        inner, section_edges = _section(t, major, following, signals_m)
        nodes += [major.node, *inner]
        edges += section_edges
    nodes.append(majors[-1].node)
    return nodes, edges, tuple(e.edge_id for e in edges)


def corridor_layout(
    spec: CorridorSpec,
) -> tuple[list[PlainNode], list[PlainEdge], dict[str, tuple[str, ...]]]:
    """Nodes, edges and routes of both directions."""
    plan = Alignment(spec.curves)
    nodes: list[PlainNode] = []
    edges: list[PlainEdge] = []
    routes: dict[str, tuple[str, ...]] = {}
    for direction in DIRECTIONS:
        d_nodes, d_edges, routes[direction] = _direction_layout(spec, plan, direction)
        nodes += d_nodes
        edges += d_edges
    return nodes, edges, routes


def _num(value: float) -> str:
    """Fixed-point text with up to 6 decimals (SUMO reads it back exactly enough)."""
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _nodes_xml(nodes: list[PlainNode]) -> Iterator[str]:
    yield "<nodes>"
    for n in nodes:
        yield (
            f'    <node id="{n.node_id}" x="{_num(n.x_m)}" y="{_num(n.y_m)}" '
            f'z="{_num(n.z_m)}" type="{n.node_type}"/>'
        )
    yield "</nodes>"


def _edge_points(by_id: dict[str, PlainNode], e: PlainEdge) -> list[tuple[float, float, float]]:
    """(x, y, z) of the edge's geometry from its start node to its end node."""
    start, end = by_id[e.from_node], by_id[e.to_node]
    return [(start.x_m, start.y_m, start.z_m), *e.inner_points, (end.x_m, end.y_m, end.z_m)]


def _lane_length_m(
    spec: CorridorSpec, by_id: dict[str, PlainNode], e: PlainEdge
) -> tuple[float, bool]:
    """The edge's length in SUMO and whether the plain XML states it (module docstring)."""
    if spec.chainage_lengths:
        return e.span_m, True
    return sum(math.dist(a, b) for a, b in pairwise(_edge_points(by_id, e))), False


def _edges_xml(spec: CorridorSpec, nodes: list[PlainNode], edges: list[PlainEdge]) -> Iterator[str]:
    by_id = {n.node_id: n for n in nodes}
    yield "<edges>"
    for e in edges:
        length_m, explicit = _lane_length_m(spec, by_id, e)
        extra = f' length="{_num(length_m)}"' if explicit else ""
        if e.inner_points:
            points = " ".join(",".join(map(_num, p)) for p in _edge_points(by_id, e))
            extra += f' shape="{points}"'
        yield (
            f'    <edge id="{e.edge_id}" from="{e.from_node}" to="{e.to_node}" numLanes="1" '
            f'speed="{_num(e.speed_mps)}" allow="rail" spreadType="center"{extra}/>'
        )
    yield "</edges>"


def _stops_xml(spec: CorridorSpec, nodes: list[PlainNode], edges: list[PlainEdge]) -> Iterator[str]:
    """One trainStop per station and direction, its end at the end of the edge."""
    by_id = {n.node_id: n for n in nodes}
    yield "<additional>"
    for e in edges:
        if e.station_number is None:
            continue
        length_m, _ = _lane_length_m(spec, by_id, e)
        yield (
            f'    <trainStop id="{e.to_node}" lane="{e.edge_id}_0" '
            f'startPos="{_num(length_m - spec.platform_length_m)}" endPos="{_num(length_m)}" '
            f'name={quoteattr(f"Station {e.station_number}")} friendlyPos="true"/>'
        )
    yield "</additional>"


def plain_xml_texts(spec: CorridorSpec) -> tuple[dict[str, str], dict[str, tuple[str, ...]]]:
    """File suffix ("nod", "edg", "add") -> XML text, and the routes."""
    nodes, edges, routes = corridor_layout(spec)
    parts = {
        "nod": _nodes_xml(nodes),
        "edg": _edges_xml(spec, nodes, edges),
        "add": _stops_xml(spec, nodes, edges),
    }
    header = '<?xml version="1.0" encoding="UTF-8"?>\n'
    return {k: header + "\n".join(v) + "\n" for k, v in parts.items()}, routes


def write_plain_xml(spec: CorridorSpec, out_dir: Path) -> PlainXml:
    """Write ``<name>.nod.xml``, ``<name>.edg.xml`` and ``<name>.add.xml`` into ``out_dir``."""
    texts, routes = plain_xml_texts(spec)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / f"{spec.name}.{k}.xml" for k in texts}
    for key, path in paths.items():
        path.write_text(texts[key], encoding="utf-8")
    return PlainXml(paths["nod"], paths["edg"], paths["add"], routes)
