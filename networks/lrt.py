"""Plain-XML generator for a double-track corridor like the dissertation's LRT example.

The default line (Thurston, §4.2: "the line is 15 miles in length, with a station stop each mile";
§3.2 and Appendix C: maximum authorised speed 50 mph) is 24140.16 m of double track with 16
stations 1609.344 m apart, MAS 22.352 m/s, plus entry track before the first station and exit track
beyond the last, in each running direction.

Layout. Chainage = x coordinate; Station 1 is at x = 0 and Station N at x = (N-1) * spacing, the
same geographic name in both directions. "up" runs on y = 0 with x increasing, "down" on
y = track_spacing_m with x decreasing (right-hand running); the two tracks share no edge or node.
Edge ids follow the running order: ``<dir>_00`` is the entry track up to the direction's first
station, ``<dir>_01`` .. ``<dir>_15`` leave its 1st .. 15th station, ``<dir>_exit`` leaves the last
one. Each station has one ``<trainStop>`` per direction on the edge ending at it. Node z gives the
elevation (flat unless ``elevation_profile_m`` says otherwise).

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
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Final
from xml.sax.saxutils import quoteattr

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

M_PER_MILE: Final = 1609.344  # international mile, exact
MAS_50_MPH_MPS: Final = 22.352  # 50 mph * 0.44704 m/s per mph; Thurston §3.2, Appendix C
DIRECTIONS: Final = ("up", "down")
STARTER_SIGNAL_OFFSET_M: Final = 1.0  # starter signal, beyond the first station's stopping point
_NAME_RE: Final = re.compile(r"[A-Za-z0-9_-]+")
_CHAINAGE_TOL_M: Final = 1e-6


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


@dataclass(frozen=True, slots=True)
class CorridorSpec:
    """Geometry of a double-track corridor; see the module docstring for the layout.

    ``elevation_profile_m`` holds ``(chainage_m, elevation_m)`` points, interpolated linearly and
    held constant beyond the ends; empty means flat at z = 0. ``block_length_m`` and
    ``signal_offsets_m`` (at most one of them) place the signals; neither means no signals.
    """

    name: str = "lrt"
    line_length_m: float = 15 * M_PER_MILE
    n_stations: int = 16
    station_spacing_m: float = M_PER_MILE
    mas_mps: float = MAS_50_MPH_MPS
    entry_track_m: float = 400.0
    exit_track_m: float = 2500.0
    platform_length_m: float = 250.0
    track_spacing_m: float = 4.0
    block_length_m: float | None = None
    signal_offsets_m: tuple[float, ...] | None = None
    elevation_profile_m: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        _require(bool(_NAME_RE.fullmatch(self.name)), "name must be [A-Za-z0-9_-]+ (file names)")
        _require(self.n_stations >= 2, "a corridor needs at least two stations")
        sizes = (self.station_spacing_m, self.mas_mps, self.platform_length_m, self.exit_track_m)
        _require(all(math.isfinite(v) and v > 0.0 for v in sizes), "need positive, finite sizes")
        _require(self.track_spacing_m > 0.0, "track_spacing_m must be positive")
        expected_m = (self.n_stations - 1) * self.station_spacing_m
        _require(
            math.isclose(self.line_length_m, expected_m, rel_tol=1e-9, abs_tol=_CHAINAGE_TOL_M),
            f"line_length_m {self.line_length_m} != (n_stations - 1) * station_spacing_m",
        )
        _require(
            self.platform_length_m <= min(self.entry_track_m, self.station_spacing_m),
            "a platform must fit on the entry track and between stations",
        )
        chainages = [c for c, _ in self.elevation_profile_m]
        _require(all(b > a for a, b in pairwise(chainages)), "profile chainages must increase")
        _require(
            all(math.isfinite(v) for p in self.elevation_profile_m for v in p),
            "elevation_profile_m must be finite",
        )
        self._check_signals()

    def _check_signals(self) -> None:
        block_m, offsets_m = self.block_length_m, self.signal_offsets_m
        _require(block_m is None or offsets_m is None, "give block_length_m or signal_offsets_m")
        _require(
            block_m is None or (math.isfinite(block_m) and block_m >= self.platform_length_m),
            "block_length_m must be finite and at least platform_length_m (a shorter block "
            "puts a signal on every platform)",
        )
        if offsets_m is not None:
            room_m = self.far_end_distance_m - STARTER_SIGNAL_OFFSET_M - _CHAINAGE_TOL_M
            _require(bool(offsets_m), "signal_offsets_m must not be empty (None: no signals)")
            _require(all(math.isfinite(o) and o >= 0.0 for o in offsets_m), "offsets must be >= 0")
            _require(all(b > a for a, b in pairwise(offsets_m)), "offsets must strictly increase")
            _require(
                offsets_m[-1] < room_m, f"signal offset {offsets_m[-1]} m: beyond the route end"
            )
        for dist_m in offsets_m or ():
            k = self._platform_holding(STARTER_SIGNAL_OFFSET_M + dist_m)
            _require(
                k is None,
                f"signal offset {dist_m} m: on the platform "
                f"of station #{k} in running order (a trainStop needs one edge)",
            )

    def _platform_holding(self, dist_m: float) -> int | None:
        """Running-order number of the station whose platform strictly contains the point."""
        k = math.ceil(dist_m / self.station_spacing_m)  # next station at or after it, 0-based
        to_stop_m = k * self.station_spacing_m - dist_m
        inside = _CHAINAGE_TOL_M < to_stop_m < self.platform_length_m - _CHAINAGE_TOL_M
        return k + 1 if inside and k < self.n_stations else None

    @property
    def far_end_distance_m(self) -> float:
        """Distance from the first station to the far end node (end of the exit track)."""
        return self.line_length_m + self.exit_track_m

    def signal_distances_m(self) -> tuple[float, ...]:
        """Signals by distance from the first station's stopping point, running direction.

        >>> CorridorSpec(block_length_m=10000.0).signal_distances_m()
        (1.0, 10001.0, 20001.0)
        >>> CorridorSpec(signal_offsets_m=(0.0, 500.0)).signal_distances_m()
        (1.0, 501.0)
        >>> CorridorSpec(block_length_m=1500.0).signal_distances_m()[:3]  # on platforms
        (1.0, 1609.344, 3218.688)
        """
        start_m = STARTER_SIGNAL_OFFSET_M
        if self.signal_offsets_m is not None:
            return tuple(start_m + o for o in self.signal_offsets_m)
        if self.block_length_m is None:
            return ()
        room_m = self.far_end_distance_m - _CHAINAGE_TOL_M - start_m
        count = math.ceil(room_m / self.block_length_m)  # k * block < room_m for k < count
        return tuple(self._snapped(start_m + k * self.block_length_m) for k in range(count))

    def _snapped(self, dist_m: float) -> float:
        """A grid signal that would stand on a platform moves to its platform end (starter)."""
        k = self._platform_holding(dist_m)
        return dist_m if k is None else (k - 1) * self.station_spacing_m

    def station_chainage_m(self, number: int) -> float:
        """Chainage of Station ``number`` (1-based, geographic).

        >>> CorridorSpec().station_chainage_m(16)
        24140.16
        """
        return (number - 1) * self.station_spacing_m

    def elevation_m(self, chainage_m: float) -> float:
        """Elevation at a chainage (linear between profile points, constant beyond them)."""
        points = self.elevation_profile_m
        if not points:
            return 0.0
        if chainage_m <= points[0][0]:
            return points[0][1]
        for (c0, z0), (c1, z1) in pairwise(points):
            if chainage_m <= c1:
                return z0 + (z1 - z0) * (chainage_m - c0) / (c1 - c0)
        return points[-1][1]


@dataclass(frozen=True, slots=True)
class PlainNode:
    """One node of the plain XML (chainage = x)."""

    node_id: str
    x_m: float
    y_m: float
    z_m: float
    node_type: str


@dataclass(frozen=True, slots=True)
class PlainEdge:
    """One edge; ``inner_chainages_m`` are elevation break points strictly inside it.

    ``station_number`` is the (geographic) number of the station the edge ends at, if any.
    """

    edge_id: str
    from_node: str
    to_node: str
    inner_chainages_m: tuple[float, ...]
    station_number: int | None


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


def _node(spec: CorridorSpec, direction: str, node_id: str, x_m: float, kind: str) -> PlainNode:
    y_m = 0.0 if direction == "up" else spec.track_spacing_m
    return PlainNode(node_id, x_m, y_m, spec.elevation_m(x_m), kind)


def _signal_chainages_m(spec: CorridorSpec, direction: str) -> list[float]:
    """Chainages of the direction's signals in running order (snapped onto elevation breaks)."""
    sign = 1.0 if direction == "up" else -1.0
    first_m = spec.station_chainage_m(1 if direction == "up" else spec.n_stations)
    breaks_m = [c for c, _ in spec.elevation_profile_m]
    chainages_m = []
    for dist_m in spec.signal_distances_m():
        x_m = first_m + sign * dist_m
        chainages_m.append(next((c for c in breaks_m if abs(c - x_m) <= _CHAINAGE_TOL_M), x_m))
    return chainages_m


def _majors(spec: CorridorSpec, direction: str, signals_m: list[float]) -> list[_Major]:
    """Entry node, stations in running order (rail_signal if a signal is there), far end."""
    d, n_stations = direction, spec.n_stations
    sign = 1.0 if d == "up" else -1.0
    numbers = list(range(1, n_stations + 1) if d == "up" else range(n_stations, 0, -1))
    first, last = spec.station_chainage_m(numbers[0]), spec.station_chainage_m(numbers[-1])
    entry_x_m = first - sign * spec.entry_track_m
    majors = [_Major(_node(spec, d, f"{d}_entry", entry_x_m, "dead_end"), f"{d}_00", None)]
    for i, n in enumerate(numbers, start=1):
        x_m = spec.station_chainage_m(n)
        signal = any(abs(s - x_m) <= _CHAINAGE_TOL_M for s in signals_m)
        node = _node(spec, d, f"{d}_st{n:02d}", x_m, "rail_signal" if signal else "priority")
        majors.append(_Major(node, f"{d}_{i:02d}" if i < len(numbers) else f"{d}_exit", n))
    end_x_m = last + sign * spec.exit_track_m
    majors.append(_Major(_node(spec, d, f"{d}_end", end_x_m, "dead_end"), "", None))
    return majors


def _section(
    spec: CorridorSpec, direction: str, major: _Major, following: _Major, signals_m: list[float]
) -> tuple[list[PlainNode], list[PlainEdge]]:
    """The signal nodes strictly inside one section and the edges covering it, in running order."""
    a, b = major.node, following.node
    sign = 1.0 if b.x_m > a.x_m else -1.0
    inside_m = [
        x
        for x in signals_m
        if sign * (x - a.x_m) > _CHAINAGE_TOL_M and sign * (b.x_m - x) > _CHAINAGE_TOL_M
    ]
    signals = [
        _node(spec, direction, f"{a.node_id}_sig{k}", x_m, "rail_signal")
        for k, x_m in enumerate(inside_m, start=1)
    ]
    bounds = [a, *signals, b]
    edges = [
        PlainEdge(
            major.edge_id + (f"b{k}" if k else ""),
            start.node_id,
            end.node_id,
            _inner_breaks(spec, start.x_m, end.x_m),
            following.station_number if end is b else None,
        )
        for k, (start, end) in enumerate(pairwise(bounds))
    ]
    return signals, edges


def _direction_layout(
    spec: CorridorSpec, direction: str
) -> tuple[list[PlainNode], list[PlainEdge], tuple[str, ...]]:
    """Nodes, edges and route of one direction."""
    signals_m = _signal_chainages_m(spec, direction)
    majors = _majors(spec, direction, signals_m)
    nodes: list[PlainNode] = []
    edges: list[PlainEdge] = []
    for major, following in pairwise(majors):
        signals, section_edges = _section(spec, direction, major, following, signals_m)
        nodes += [major.node, *signals]
        edges += section_edges
    nodes.append(majors[-1].node)
    return nodes, edges, tuple(e.edge_id for e in edges)


def _inner_breaks(spec: CorridorSpec, from_m: float, to_m: float) -> tuple[float, ...]:
    """Elevation break points strictly between two chainages, in running order."""
    lo, hi = sorted((from_m, to_m))
    inner = [
        c for c, _ in spec.elevation_profile_m if lo + _CHAINAGE_TOL_M < c < hi - _CHAINAGE_TOL_M
    ]
    return tuple(inner if to_m > from_m else reversed(inner))


def corridor_layout(
    spec: CorridorSpec,
) -> tuple[list[PlainNode], list[PlainEdge], dict[str, tuple[str, ...]]]:
    """Nodes, edges and routes of both directions."""
    nodes: list[PlainNode] = []
    edges: list[PlainEdge] = []
    routes: dict[str, tuple[str, ...]] = {}
    for direction in DIRECTIONS:
        d_nodes, d_edges, routes[direction] = _direction_layout(spec, direction)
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


def _edge_points(
    spec: CorridorSpec, by_id: dict[str, PlainNode], e: PlainEdge
) -> list[tuple[float, float]]:
    """(x, z) of the edge's geometry from its start node to its end node."""
    start, end = by_id[e.from_node], by_id[e.to_node]
    inner = [(c, spec.elevation_m(c)) for c in e.inner_chainages_m]
    return [(start.x_m, start.z_m), *inner, (end.x_m, end.z_m)]


def _edges_xml(spec: CorridorSpec, nodes: list[PlainNode], edges: list[PlainEdge]) -> Iterator[str]:
    by_id = {n.node_id: n for n in nodes}
    yield "<edges>"
    for e in edges:
        shape = ""
        if e.inner_chainages_m:
            y_m = _num(by_id[e.from_node].y_m)
            points = " ".join(f"{_num(x)},{y_m},{_num(z)}" for x, z in _edge_points(spec, by_id, e))
            shape = f' shape="{points}"'
        yield (
            f'    <edge id="{e.edge_id}" from="{e.from_node}" to="{e.to_node}" numLanes="1" '
            f'speed="{_num(spec.mas_mps)}" allow="rail" spreadType="center"{shape}/>'
        )
    yield "</edges>"


def _stops_xml(spec: CorridorSpec, nodes: list[PlainNode], edges: list[PlainEdge]) -> Iterator[str]:
    """One trainStop per station and direction, its end at the end of the edge (3D length)."""
    by_id = {n.node_id: n for n in nodes}
    yield "<additional>"
    for e in edges:
        if e.station_number is None:
            continue
        points = _edge_points(spec, by_id, e)
        length_m = sum(math.dist(a, b) for a, b in pairwise(points))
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
