"""Interlocking on the track graph: which track each train may use next, and deadlocks.

Pure logic (no SUMO): the state is what the interlocking has granted, a step is a transition
from the trains' positions to the new state and each train's limit.  Rules, in the order a
train's route is walked ahead of its front, piece by piece (capacity.model.track_graph):

1. **Opposing use.**  A section held by another train that runs it the other way (the other
   edge of a bidi pair) stops the walk at the start of that section.
2. **Single track.**  A run of bidirectional sections between two passing places (joined by
   plain junctions, no switch) is entered only under a *direction lock*: the whole run, locked
   for the edges the first train uses.  Trains the same way join the lock; a train the other
   way waits at the start of the run until the last holder's tail has left it.  First come,
   first served, in the order the trains are given (the timetable order): once a train waits
   for a locked run, a train after it in that order no longer joins the lock (no stream of
   trains one way starves the other).  A *stub* (``stubs``: a terminal's platform track,
   ending at a buffer stop) is a run one train holds at a time: a train entering it must come
   out the same way, so one the same way behind it waits too.
3. **Conflicting movements.**  A movement through a junction that conflicts with one another
   train holds (a switch set the other way, a merge, a flat crossing) stops the walk at the
   junction until that train's tail has cleared it.
4. **Another route's train ahead.**  A train of another route (another service, merged onto
   this track) on an edge ahead stops the walk at its tail (``follow_tail``: moving block) or
   short of that edge's piece (fixed block: the section is its block); one that holds the edge
   ahead of itself (it is about to take it, at a merge) stops the walk short of the piece.
Following a train of the same route is not the interlocking's business: the signalling scheme
gives that limit (fixed block: signals; moving block: the tail ahead).

A train refused a piece stops short of it at its *stopping point*:

- ``clearance_m`` short of it where it begins at a junction the train would foul standing
  there (a movement conflicting with its own passes between two other sections: a merge, a
  diamond), the fouling point -- or at a signal of its route within that clearance at or
  before the previous piece's start (a signal a junction or more before the fouling one, such
  as a scissors' home signal, marks the fouling point);
- at the piece itself at a plain junction (a signal on plain track) or a facing switch (every
  movement conflicting with its own enters or leaves the section it stands on: occupancy
  protects it).

A piece's stopping point is never beyond a later piece's (the lowest from it on), and the walk
takes a piece as soon as its stopping point lies within the horizon.

A train *holds* the track from its tail to its front plus ``horizon_m`` ahead (its braking
distance: what it must be sure of), up to its limit; everything behind its tail is released
at once (``Release.SECTIONAL``), or, with ``Release.ROUTE`` (fixed block), a signal-to-signal
route as a whole once the tail has passed the route's exit signal (``signals_m``: each route's
signals by route position; beyond its last signal, and on a route without signals, the track
is released behind the tail as with sectional release).  A front counts as on a piece once
it is more than ``ON_PIECE_M`` past the piece's start: a train standing at its limit (within the
controller's tolerance) does not take the piece beyond it.  A train *waits for* the trains
that stop its walk; a cycle of waits among trains that all stand still is a deadlock
(:class:`Deadlock`, naming the trains and the sections), never a hang.
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_right
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum

from capacity.model.track_graph import (
    JunctionKind,
    Movement,
    RoutePiece,
    TrackGraph,
    single_track_runs,
)

ON_PIECE_M = 1e-3


class Release(StrEnum):
    """When the track a train holds behind its tail is given back (the study's ``release``)."""

    SECTIONAL = "sectional"  # piece by piece, as the tail leaves it
    ROUTE = "route"  # a signal-to-signal route at once, when the tail passes its exit signal


class Deadlock(RuntimeError):
    """Trains that wait for each other in a cycle, all standing."""

    def __init__(self, trains: Sequence[str], sections: Sequence[str]) -> None:
        self.trains, self.sections = tuple(trains), tuple(sections)
        super().__init__(f"deadlock: trains {', '.join(self.trains)} wait for each other "
                         f"on sections {', '.join(self.sections)}")


@dataclass(frozen=True, slots=True)
class TrainOnRoute:
    """A train on its route: route positions (m) of its front and tail, and how far ahead of
    its front it must hold the track; ``standing`` when it is not moving."""

    train: str
    pieces: tuple[RoutePiece, ...]
    front_m: float
    tail_m: float
    horizon_m: float
    standing: bool = False
    route: str = ""  # trains on one route follow each other by the signalling scheme

    def body(self) -> dict[str, float]:
        """The edges under the train, each with how far along it the tail is (0: before it)."""
        return {p.edge: max(self.tail_m - p.start_m, 0.0) for p in self.pieces
                if p.end_m > self.tail_m and p.start_m < self.front_m}


@dataclass(frozen=True, slots=True)
class Hold:
    """What one train holds: edges (the way it runs each section) and junction movements."""

    edges: frozenset[str] = frozenset()
    movements: frozenset[Movement] = frozenset()


@dataclass(frozen=True, slots=True)
class Lock:
    """A single-track run locked for the edges its holders run it by."""

    edges: frozenset[str]
    holders: frozenset[str]


@dataclass(frozen=True, slots=True)
class InterlockingState:
    holds: Mapping[str, Hold] = field(default_factory=dict)
    locks: Mapping[int, Lock] = field(default_factory=dict)  # by run index


@dataclass(frozen=True, slots=True)
class Grant:
    """A train's limit (route position its front may not pass; inf: none) and who stops it."""

    limit_m: float
    waits_for: frozenset[str] = frozenset()
    at_section: str = ""


@dataclass(frozen=True, slots=True)
class Interlocking:
    """The rules above on one graph; :meth:`step` is the transition."""

    graph: TrackGraph
    clearance_m: float = 0.0  # how far short of a refused piece a train stops
    follow_tail: bool = True  # behind a train of another route: to its tail (moving block)
    release: Release = Release.SECTIONAL
    signals_m: Mapping[str, tuple[float, ...]] = field(default_factory=dict)  # by route
    stubs: frozenset[str] = frozenset()  # sections of the runs one train at a time may hold
    runs: tuple[frozenset[str], ...] = field(init=False)
    _run_of: dict[str, int] = field(init=False, repr=False, compare=False)
    _plain: frozenset[str] = field(init=False, repr=False, compare=False)
    # by route: its pieces and their stopping points (computed on first use)
    _stops: dict[str, tuple[tuple[RoutePiece, ...], tuple[float, ...]]] = field(
        init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        runs = single_track_runs(self.graph)
        object.__setattr__(self, "runs", runs)
        object.__setattr__(self, "_run_of", {s: i for i, r in enumerate(runs) for s in r})
        object.__setattr__(self, "_plain", frozenset(
            j.id for j in self.graph.junctions if j.kind is JunctionKind.PLAIN))
        object.__setattr__(self, "_stops", {})

    def step(self, state: InterlockingState, trains: Sequence[TrainOnRoute]
             ) -> tuple[InterlockingState, dict[str, Grant]]:
        """Walk every train's route in the given order; raise Deadlock on a standing cycle."""
        holds = {t.train: self._kept(t, state.holds.get(t.train, Hold())) for t in trains}
        locks = self._released(state.locks, holds)
        grants: dict[str, Grant] = {}
        waiting: dict[int, set[str]] = {}  # run -> trains refused by its lock, in order
        bodies = {t.train: (t.route, t.body()) for t in trains}
        for t in trains:
            grants[t.train], holds[t.train] = self._walk(t, holds, locks, waiting, bodies)
        _check_deadlock(trains, grants)
        return InterlockingState(holds, locks), grants

    def refuses(self, state: InterlockingState, train: str, pieces: Iterable[RoutePiece]
                ) -> bool:
        """Whether a train may not be put on ``pieces`` (where it would stand): one lies on
        a section another train holds, or in a single-track run locked the other way."""
        held = {self.graph.section_of(e).id
                for k, h in state.holds.items() if k != train for e in h.edges}
        for p in pieces:
            lock = state.locks.get(self._run_of.get(p.section, -1))
            if p.section in held or (lock is not None and p.edge not in lock.edges):
                return True
        return False

    def _kept(self, t: TrainOnRoute, before: Hold) -> Hold:
        """The track under the train, and what it held that is not released yet: sectional
        release behind the tail (a movement once the tail has cleared its junction), or whole
        routes (:meth:`_released_to_m`)."""
        released_m = self._released_to_m(t)
        live = [p for p in t.pieces if p.end_m > released_m]
        under = [p for p in live if p.end_m > t.tail_m and p.start_m < t.front_m - ON_PIECE_M]
        edges = {p.edge for p in under} | ({p.edge for p in live} & before.edges)
        moves = {self.graph.movement(a.edge, b.edge) for a, b in itertools.pairwise(t.pieces)
                 if self._holds_movement(t, a, b, released_m)}
        return Hold(frozenset(edges), frozenset(moves & before.movements
                                                | set(self._movements(under))))

    def _holds_movement(self, t: TrainOnRoute, a: RoutePiece, b: RoutePiece,
                        released_m: float) -> bool:
        """Whether the movement from piece ``a`` onto ``b`` is not released: the tail has not
        cleared its junction, or (route release) the route it is on -- from the last signal at
        or before the junction -- is not released yet."""
        return b.start_m > t.tail_m or (self.release is Release.ROUTE and a.end_m >= released_m)

    def _released_to_m(self, t: TrainOnRoute) -> float:
        """The route position behind which the train's hold is released: its tail (sectional
        release), or the last signal its tail has passed (route release: the routes behind it
        are cleared; -inf before it has passed one); beyond the route's last signal, or on a
        route without signals, there are no routes to hold: its tail."""
        signals_m = self.signals_m.get(t.route, ())
        if self.release is Release.SECTIONAL or not signals_m or t.tail_m >= signals_m[-1]:
            return t.tail_m
        passed = bisect_right(signals_m, t.tail_m)
        return signals_m[passed - 1] if passed else -math.inf

    def _movements(self, pieces: Sequence[RoutePiece]) -> Iterable[Movement]:
        for a, b in itertools.pairwise(pieces):
            yield self.graph.movement(a.edge, b.edge)

    def _released(self, locks: Mapping[int, Lock], holds: Mapping[str, Hold]
                  ) -> dict[int, Lock]:
        """Locks whose holders still hold track in the run (a lock with none left is gone)."""
        out = {}
        for run, lock in locks.items():
            inside = frozenset(k for k in lock.holders if k in holds and any(
                self._run_of.get(self.graph.section_of(e).id) == run for e in holds[k].edges))
            if inside:
                out[run] = replace(lock, holders=inside)
        return out

    def _walk(self, t: TrainOnRoute, holds: Mapping[str, Hold], locks: dict[int, Lock],
              waiting: dict[int, set[str]], bodies: Mapping[str, tuple[str, dict[str, float]]]
              ) -> tuple[Grant, Hold]:
        """The train's limit, and its hold up to there or to its horizon; locks it takes are
        added to ``locks``, a run whose lock refuses it to ``waiting``."""
        own = holds[t.train]
        edges, movements = set(own.edges), set(own.movements)
        others = {k: h for k, h in holds.items() if k != t.train}
        rivals = {k: b for k, (route, b) in bodies.items() if route != t.route}
        previous: RoutePiece | None = None
        for piece, stop_m in zip(t.pieces, self.stopping_points_m(t.route, t.pieces),
                                 strict=True):
            if piece.end_m <= t.tail_m:
                continue
            if stop_m > t.front_m + t.horizon_m:
                break
            followed = self._followed(t, piece, rivals)
            if piece.edge not in own.edges:
                merging = {k for k, body in rivals.items()
                           if piece.edge in others[k].edges and piece.edge not in body}
                stop = self._blocked(t.train, piece, previous, others, locks, waiting, merging)
                if stop is not None:
                    self._wait(t.train, piece, locks, waiting)
                    hold = Hold(frozenset(edges), frozenset(movements))
                    return Grant(_short_of(t, piece, stop_m), stop, piece.section), hold
            self._take_lock(t.train, t.pieces, piece, locks)
            if previous is not None:
                movements.add(self.graph.movement(previous.edge, piece.edge))
            edges.add(piece.edge)
            if followed:  # the piece is this train's next (no one merges in), behind them
                hold = Hold(frozenset(edges), frozenset(movements))
                return Grant(self._behind_m(t, piece, stop_m, followed),
                             frozenset(followed), piece.section), hold
            previous = piece
        return Grant(math.inf), Hold(frozenset(edges), frozenset(movements))

    @staticmethod
    def _followed(t: TrainOnRoute, piece: RoutePiece,
                  rivals: Mapping[str, dict[str, float]]) -> dict[str, float]:
        """Trains of other routes on ``piece``'s edge ahead of the front: their tails' route
        positions on this train's route."""
        tails = {k: piece.start_m + b[piece.edge] for k, b in rivals.items() if piece.edge in b}
        return {k: pos for k, pos in tails.items() if pos > t.front_m - ON_PIECE_M}

    def _behind_m(self, t: TrainOnRoute, piece: RoutePiece, stop_m: float,
                  followed: Mapping[str, float]) -> float:
        """Where a train stops behind trains of another route ahead on ``piece``: at the
        last one's tail (moving block), or short of the piece if it is not on it yet."""
        tail_m = min(followed.values())
        if self.follow_tail or piece.start_m <= t.front_m:
            return tail_m
        return _short_of(t, piece, stop_m)

    def stopping_points_m(self, route: str, pieces: tuple[RoutePiece, ...]
                          ) -> tuple[float, ...]:
        """Each piece's stopping point on a route (see the module docstring)."""
        cached = self._stops.get(route)
        if cached is None or cached[0] is not pieces:
            cached = (pieces, self._stopping_points_m(route, pieces))
            self._stops[route] = cached
        return cached[1]

    def _stopping_points_m(self, route: str, pieces: Sequence[RoutePiece]
                           ) -> tuple[float, ...]:
        signals_m = self.signals_m.get(route, ())
        raw = [pieces[0].start_m] if pieces else []
        for previous, piece in itertools.pairwise(pieces):
            movement = self.graph.movement(previous.edge, piece.edge)
            if not self._fouls(movement, previous):
                raw.append(piece.start_m)
                continue
            clear_m = piece.start_m - self.clearance_m
            at = bisect_right(signals_m, previous.start_m + ON_PIECE_M)
            raw.append(max(clear_m, signals_m[at - 1]) if at else clear_m)
        lowest = list(itertools.accumulate(reversed(raw), min))
        return tuple(reversed(lowest))

    def _fouls(self, movement: Movement, previous: RoutePiece) -> bool:
        """Whether a train standing at the end of ``previous`` fouls a movement conflicting
        with ``movement``: one between two sections neither of which it stands on."""
        if movement.junction in self._plain:
            return False
        own = previous.section
        return any(self.graph.section_of(m.from_edge).id != own
                   and self.graph.section_of(m.to_edge).id != own
                   for m in self.graph.conflicting(movement))

    def _blocked(self, train: str, piece: RoutePiece, previous: RoutePiece | None,
                 others: Mapping[str, Hold], locks: Mapping[int, Lock],
                 waiting: Mapping[int, set[str]], merging: set[str]) -> frozenset[str] | None:
        """The trains that forbid entering ``piece`` (None: free): ``merging`` trains of
        other routes hold it already (first come, first served)."""
        section = self.graph.section_of(piece.edge)
        blocking = {k for k, h in others.items()
                    if any(e in h.edges for e in section.edges if e != piece.edge)} | merging
        run = self._run_of.get(section.id)
        if run is not None and run in locks:
            lock = locks[run]
            if piece.edge not in lock.edges or section.id in self.stubs:
                blocking |= lock.holders - {train}
            elif train not in lock.holders:
                blocking |= waiting.get(run, set())
        if previous is not None:
            foes = set(self.graph.conflicting(self.graph.movement(previous.edge, piece.edge)))
            blocking |= {k for k, h in others.items() if h.movements & foes}
        return frozenset(blocking) or None

    def _wait(self, train: str, piece: RoutePiece, locks: Mapping[int, Lock],
              waiting: dict[int, set[str]]) -> None:
        """Queue a train that a run's lock refuses (a lock it could join is no refusal)."""
        run = self._run_of.get(piece.section)
        if run is not None and run in locks and piece.edge not in locks[run].edges:
            waiting.setdefault(run, set()).add(train)

    def _take_lock(self, train: str, route: Sequence[RoutePiece], piece: RoutePiece,
                   locks: dict[int, Lock]) -> None:
        run = self._run_of.get(piece.section)
        if run is None:
            return
        run_edges = frozenset(p.edge for p in route if p.section in self.runs[run])
        lock = locks.get(run)
        if lock is None:
            locks[run] = Lock(run_edges, frozenset({train}))
        elif train not in lock.holders:
            locks[run] = replace(lock, edges=lock.edges | run_edges,
                                 holders=lock.holders | {train})


def _short_of(t: TrainOnRoute, piece: RoutePiece, stop_m: float) -> float:
    """Where a train refused ``piece`` stops: its stopping point, or the piece itself once
    the front is past that point."""
    return stop_m if stop_m > t.front_m + ON_PIECE_M else piece.start_m


def _check_deadlock(trains: Sequence[TrainOnRoute], grants: Mapping[str, Grant]) -> None:
    """A cycle of waits among standing trains is a deadlock."""
    standing = {t.train for t in trains if t.standing}
    waits = {k: sorted(g.waits_for & standing) for k, g in grants.items() if k in standing}
    cycle = wait_cycle(waits)
    if cycle:
        raise Deadlock(cycle, sorted({grants[k].at_section for k in cycle}))


def wait_cycle(graph: Mapping[str, Sequence[str]]) -> list[str]:
    """One cycle of a wait-for graph (its trains in order), or []."""
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> list[str]:
        state[node] = 1
        path.append(node)
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                return path[path.index(nxt):]
            if nxt not in state and (found := visit(nxt, path)):
                return found
        path.pop()
        state[node] = 2
        return []

    for node in sorted(graph):
        if node not in state and (found := visit(node, [])):
            return found
    return []
