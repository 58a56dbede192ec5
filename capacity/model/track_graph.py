"""The track as a graph: physical sections, the junctions between them, signals and platforms.

A *section* is one piece of physical track: a SUMO edge, or an edge and its ``bidi`` partner
(the same rails run both ways), so occupancy is per section whichever way a train runs.  A
*movement* is a way through a junction, from one edge onto the next (SUMO's connection).  Two
movements *conflict* when they cannot be used at once: they leave or enter the same section
(a switch: diverging, merging, or the two directions of one track) or SUMO's junction logic
makes them foes (a diamond crossing).  A *signal* is a ``rail_signal`` junction with the edges
whose movements it controls (it faces trains arriving on them); a *platform* is a trainStop (or
a busStop on rail) with its real length.

The graph is built from any SUMO network by networks.track_graph; the generated lines and user
networks alike.  Positions along an edge are metres from its start, as SUMO counts them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum


class JunctionKind(StrEnum):
    """What a junction is for the trains (from its movements, not from SUMO's node type)."""

    PLAIN = "plain"  # one way on, one way off per direction (or a signal on plain track)
    SWITCH = "switch"  # a track diverges or merges: movements share a section
    CROSSING = "crossing"  # movements on different tracks that are foes (a diamond)
    END = "end"  # the track ends: a buffer stop, or the edge of the network


@dataclass(frozen=True, slots=True)
class Section:
    """One physical track: ``edges`` are one SUMO edge, or an edge and its bidi partner."""

    id: str
    edges: tuple[str, ...]
    length_m: float

    @property
    def bidirectional(self) -> bool:
        return len(self.edges) == 2


@dataclass(frozen=True, slots=True)
class Movement:
    """A way through ``junction`` from edge ``from_edge`` onto edge ``to_edge``; ``length_m``
    is the junction-internal lane SUMO adds to route distances (0 without internal links)."""

    junction: str
    from_edge: str
    to_edge: str
    length_m: float = 0.0


@dataclass(frozen=True, slots=True)
class Junction:
    id: str
    kind: JunctionKind
    movements: tuple[Movement, ...]


@dataclass(frozen=True, slots=True)
class Signal:
    """A ``rail_signal`` junction and the edges it faces (trains arriving on them stop there)."""

    junction: str
    facing_edges: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Platform:
    """A stop on one edge, from ``start_m`` to ``end_m`` along it."""

    id: str
    name: str
    edge: str
    start_m: float
    end_m: float

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m


@dataclass(frozen=True, slots=True)
class RoutePiece:
    """A section as a route crosses it: the edge used and its span along the route."""

    section: str
    edge: str
    start_m: float
    end_m: float


@dataclass(frozen=True, slots=True)
class TrackGraph:
    """Sections, junctions, signals and platforms of one network, with the lookups a train
    control needs: the section of an edge, the movements out of an edge, the conflicts."""

    sections: tuple[Section, ...]
    junctions: tuple[Junction, ...]
    signals: tuple[Signal, ...]
    platforms: tuple[Platform, ...]
    conflicts: frozenset[frozenset[Movement]]
    _section_of: dict[str, Section] = field(init=False, repr=False, compare=False)
    _out: dict[str, tuple[Movement, ...]] = field(init=False, repr=False, compare=False)
    _edge_length: dict[str, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        section_of = {e: s for s in self.sections for e in s.edges}
        out: dict[str, list[Movement]] = {}
        for m in (m for j in self.junctions for m in j.movements):
            out.setdefault(m.from_edge, []).append(m)
        object.__setattr__(self, "_section_of", section_of)
        object.__setattr__(self, "_out", {e: tuple(ms) for e, ms in out.items()})
        object.__setattr__(self, "_edge_length", {e: s.length_m for e, s in section_of.items()})

    @classmethod
    def of(cls, sections: Sequence[Section], junctions: Sequence[Junction],
           signals: Sequence[Signal] = (), platforms: Sequence[Platform] = (),
           foes: frozenset[frozenset[Movement]] = frozenset()) -> TrackGraph:
        """A graph whose conflicts are the movements through one junction that share a
        section, plus the given ``foes`` (pairs SUMO's junction logic makes foes)."""
        section_of = {e: s for s in sections for e in s.edges}
        shared = {frozenset((a, b)) for j in junctions
                  for i, a in enumerate(j.movements) for b in j.movements[i + 1:]
                  if shared_section(a, b, section_of)}
        return cls(tuple(sections), tuple(junctions), tuple(signals), tuple(platforms),
                   frozenset(shared) | foes)

    def section_of(self, edge: str) -> Section:
        """The physical section an edge runs on (KeyError for an edge not in the graph)."""
        return self._section_of[edge]

    def movements_from(self, edge: str) -> tuple[Movement, ...]:
        """The ways on from the end of ``edge`` (empty where the track ends)."""
        return self._out.get(edge, ())

    def movement(self, from_edge: str, to_edge: str) -> Movement:
        """The movement from one edge onto the next (KeyError if they are not connected)."""
        for m in self.movements_from(from_edge):
            if m.to_edge == to_edge:
                return m
        raise KeyError(f"no movement from edge {from_edge!r} onto {to_edge!r}")

    def conflicting(self, movement: Movement) -> Iterator[Movement]:
        """The movements that cannot be used while ``movement`` is."""
        for pair in self.conflicts:
            if movement in pair:
                yield from (m for m in pair if m != movement)

    def route(self, edges: Sequence[str]) -> tuple[RoutePiece, ...]:
        """The sections a route of consecutive edges crosses, with their spans along the route
        (junction-internal lengths between them, as SUMO counts route distances)."""
        pieces: list[RoutePiece] = []
        pos_m = 0.0
        for i, edge in enumerate(edges):
            if i > 0:
                pos_m += self.movement(edges[i - 1], edge).length_m
            end_m = pos_m + self._edge_length[edge]
            pieces.append(RoutePiece(self.section_of(edge).id, edge, pos_m, end_m))
            pos_m = end_m
        return tuple(pieces)

    def platforms_on(self, edges: Sequence[str]) -> tuple[Platform, ...]:
        """The platforms on a route's edges, in route order."""
        order = {e: i for i, e in enumerate(edges)}
        found = [p for p in self.platforms if p.edge in order]
        return tuple(sorted(found, key=lambda p: (order[p.edge], p.start_m)))


def route_position_m(pieces: Sequence[RoutePiece], edge: str, offset_m: float) -> float:
    """The route position of ``offset_m`` along ``edge`` (the edge's first use on the route)."""
    for piece in pieces:
        if piece.edge == edge:
            return piece.start_m + offset_m
    raise KeyError(f"edge {edge!r} is not on the route")


def shared_section(a: Movement, b: Movement, section_of: Mapping[str, Section]) -> bool:
    """Whether two movements leave or enter the same physical section."""
    ends_a = {section_of[a.from_edge].id, section_of[a.to_edge].id}
    ends_b = {section_of[b.from_edge].id, section_of[b.to_edge].id}
    return bool(ends_a & ends_b)


def single_track_runs(graph: TrackGraph) -> tuple[frozenset[str], ...]:
    """The runs of bidirectional sections joined by plain junctions (between passing places)."""
    bidi = {s.id for s in graph.sections if s.bidirectional}
    neighbours: dict[str, set[str]] = {s: set() for s in bidi}
    for j in graph.junctions:
        if j.kind is not JunctionKind.PLAIN:
            continue
        for m in j.movements:
            a, b = graph.section_of(m.from_edge).id, graph.section_of(m.to_edge).id
            if a in bidi and b in bidi and a != b:
                neighbours[a].add(b)
                neighbours[b].add(a)
    runs, seen = [], set()
    for start in sorted(bidi):
        if start in seen:
            continue
        run, todo = set(), [start]
        while todo:
            s = todo.pop()
            if s not in run:
                run.add(s)
                todo.extend(neighbours[s] - run)
        seen |= run
        runs.append(frozenset(run))
    return tuple(runs)


def routes_share_track(graph: TrackGraph, routes: Sequence[Sequence[str]]) -> bool:
    """Whether two of the routes run over one physical section (either way)."""
    seen: set[str] = set()
    for edges in routes:
        sections = {graph.section_of(e).id for e in edges}
        if sections & seen:
            return True
        seen |= sections
    return False
