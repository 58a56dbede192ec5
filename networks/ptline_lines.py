"""A line's running directions from netconvert's ptLines, with a note for every guess.

Used by ``capacity import-osm`` (networks.osm_import) and by a user-network folder that gives
``ptlines_file`` and ``lines`` instead of written routes (networks.user).  The ptLines of a
``--ptline-output`` file are grouped by their ``line`` (the OSM route's ``ref``, else its name)
and each group becomes at most two directions, ``up`` and ``down``:

1. **up** is the group's first ptLine that makes a route with a stop (networks.ptlines
   ``ptline_route``: gaps bridged on the net, rings cut, stops placed), with ``ENTRY_M`` of
   track behind its first stop where the net has it; a first stop with less than ``ROOM_M``
   behind it is not served (a train is inserted standing at its first stop).
2. **down** is the next ptLine of the group that makes a route with a stop over none of up's
   edges the same way (with ``ENTRY_M``, else ``ROOM_M``, else no entry track, whichever first
   keeps off up's edges);
3. else up the other way over its edges' bidi partners (networks.ptlines.reversed_line);
4. else, where the import left the line one-way but for stretches of track both ways (a
   terminus area), the other way over the longest such stretch of up that reaches a platform of
   one of up's stations, routed on to it on the net (``_back_over_bidi``);
5. else none: the line runs up alone.

Every ptLine left out, stop not served and direction guessed is in ``DerivedLine.notes``:
the importer prints them, a user study's summary says them.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final

from networks.ptlines import (
    LineRoute,
    PtLine,
    Stop,
    path_between,
    ptline_route,
    read_ptlines,
    reversed_line,
    route_length_m,
)

__all__ = ["ENTRY_M", "ROOM_M", "DerivedLine", "derived_line", "ptline_groups"]

#: A line's route starts this far behind its first stop where the net has the track
#: (networks.ptlines.ptline_route ``entry_m``): room for a train to be inserted there.
ENTRY_M: Final = 250.0
#: A first stop with less track than this behind it on the route is not served: no room to
#: insert a train there (the generic EMU is 97 m long).
ROOM_M: Final = 100.0
_ENTRIES_M: Final = (ENTRY_M, ROOM_M, 0.0)


@dataclass(frozen=True, slots=True)
class DerivedLine:
    """One line: its file stem, title, directions, and what was left out or guessed, and why."""

    slug: str
    title: str
    directions: dict[str, LineRoute]
    notes: tuple[str, ...] = ()

    def summary(self) -> str:
        """``S42 (S42: Ring ...): up 37.00 km, 27 stops; down ...`` and the notes below."""
        parts = [f"{name} {d.length_m / 1000:.2f} km, {len(d.stops)} stops"
                 for name, d in self.directions.items()]
        notes = "".join(f"\n    {n}" for n in self.notes)
        return f"{self.slug} ({self.title}): {'; '.join(parts)}{notes}"


def ptline_groups(ptlines_file: Path, only: Sequence[str] = ()) -> dict[str, list[PtLine]]:
    """The ptLines by line (``line`` ref, else name), file order; only the ``only`` ones (by
    ref or name; none: all)."""
    groups: dict[str, list[PtLine]] = {}
    for ptline in read_ptlines(ptlines_file):
        key = ptline.line or ptline.name or ptline.ptline_id
        if not only or key in only or ptline.name in only:
            groups.setdefault(key, []).append(ptline)
    return groups


def derived_line(net: Any, stops: Mapping[str, Stop], key: str, ptlines: Sequence[PtLine]
                 ) -> DerivedLine | None:
    """The line's directions from its ptLines (module docstring), or None if no up."""
    notes: list[str] = []
    rest = list(ptlines)
    first = _first_direction(net, stops, rest, "up", notes, avoid=())
    if first is None:
        return None
    ptline, up = first
    second = _first_direction(net, stops, rest, "down", notes, avoid=up.route)
    down = None if second is None else second[1]
    if down is None:
        down = _other_way(net, stops, up, ptlines[0].vclass, notes)
    notes += [f"ptLine {p.ptline_id} ({p.name}): not used, the line has its two directions"
              for p in rest]
    directions = {"up": up} if down is None else {"up": up, "down": down}
    return DerivedLine(slug(key), ptline.name or key, directions, tuple(notes))


def slug(key: str) -> str:
    """A file stem from a line's ref: letters, digits, ``-`` and ``_`` (``line`` if none)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", key).strip("_") or "line"


def _first_direction(net: Any, stops: Mapping[str, Stop], rest: list[PtLine], name: str,
                     notes: list[str], avoid: Sequence[str]) -> tuple[PtLine, LineRoute] | None:
    """Rules 1 and 2: the first ptLine of ``rest`` that makes a route with a stop over none of
    ``avoid``'s edges; it and those before it are taken off ``rest``."""
    while rest:
        ptline = rest.pop(0)
        route = _route(net, stops, ptline, avoid)
        if isinstance(route, str):
            notes.append(f"{name}: ptLine {ptline.ptline_id} ({ptline.name}) left out: {route}")
            continue
        route, dropped = _with_room(net, stops, route)
        if dropped:
            notes.append(f"{name}: its first stop(s) {', '.join(dropped)} have less than "
                         f"{ROOM_M:g} m of track behind them for a train: not served")
        if route.skipped:
            notes.append(f"{name}: ptLine {ptline.ptline_id}'s stops "
                         f"{', '.join(route.skipped)} are not on its route: not served")
        return ptline, route
    return None


def _route(net: Any, stops: Mapping[str, Stop], ptline: PtLine, avoid: Sequence[str]
           ) -> LineRoute | str:
    """The ptLine's route with the most entry track of ``_ENTRIES_M`` that keeps off
    ``avoid``'s edges and has a stop, else why not."""
    why = "it keeps no stop"
    for entry_m in _ENTRIES_M:
        try:
            route = ptline_route(net, stops, ptline, entry_m=entry_m)
        except ValueError as exc:
            why = str(exc)
            continue
        if set(route.route) & set(avoid):
            why = "it runs the same way as up over the same edges (the import left it one-way)"
        elif route.stops:
            return _in_running_order(stops, route)
    return why


def _other_way(net: Any, stops: Mapping[str, Stop], up: LineRoute, vclass: str,
               notes: list[str]) -> LineRoute | None:
    """Rules 3 to 5: up reversed, else back over its longest stretch both ways, else None."""
    try:
        reversed_up = reversed_line(net, stops, up, vclass)
        notes.append("down: up the other way over the same tracks (no ptLine of its own)")
        return reversed_up
    except ValueError as exc:
        reason = str(exc)
    back = _back_over_bidi(net, stops, up, vclass)
    if back is None:
        notes.append(f"down: none, up does not run the other way ({reason})")
        return None
    notes.append(f"down: no ptLine of its own and up is one-way in parts: {back.length_m:.0f} m "
                 f"back from up's track both ways to {stops[back.stops[0]].name}'s other "
                 "platform")
    return back


def _bidi_runs(net: Any, route: Sequence[str]) -> list[list[str]]:
    """The stretches of ``route`` whose every edge has a bidi partner, longest first."""
    runs: list[list[str]] = [[]]
    for edge in route:
        if net.getEdge(edge).getBidi() is None:
            runs.append([])
        else:
            runs[-1].append(edge)
    return sorted((r for r in runs if r), key=lambda r: -route_length_m(net, r))


def _back_over_bidi(net: Any, stops: Mapping[str, Stop], up: LineRoute, vclass: str
                    ) -> LineRoute | None:
    """Rule 4: a stretch of up reversed, routed on to the nearest platform of one of up's
    stations off up's edges; the longest stretch that reaches one."""
    names = {stops[s].name for s in up.stops}
    for run in _bidi_runs(net, up.route):
        back = [net.getEdge(e).getBidi().getID() for e in reversed(run)]
        ways = [(path, stop) for stop in stops.values() if stop.name in names
                if (path := path_between(net, back[-1], stop.edge_id, vclass)) is not None
                and not set(path) & set(up.route)]
        if ways:
            path, stop = min(ways, key=lambda w: route_length_m(net, w[0][1:]))
            route = (*back, *path[1:])
            if len(set(route)) == len(route):
                return LineRoute(route, (stop.stop_id,), route_length_m(net, route))
    return None


def _with_room(net: Any, stops: Mapping[str, Stop], line: LineRoute
               ) -> tuple[LineRoute, tuple[str, ...]]:
    """The line from its first stop with ``ROOM_M`` of its route behind it, and the stops left
    out before it."""
    start_m, behind = 0.0, {}
    for edge in line.route:
        behind[edge] = start_m
        start_m += net.getEdge(edge).getLength()
    kept = list(line.stops)
    while len(kept) > 1 and behind[stops[kept[0]].edge_id] + stops[kept[0]].end_m < ROOM_M:
        kept.pop(0)
    dropped = line.stops[:len(line.stops) - len(kept)]
    return replace(line, stops=tuple(kept)), dropped


def _in_running_order(stops: Mapping[str, Stop], line: LineRoute) -> LineRoute:
    """The line with its stops in running order along its route (a ptLine may list a
    station's stops out of order where the import placed them on other platforms)."""
    index = {edge: k for k, edge in enumerate(line.route)}
    ordered = sorted(line.stops, key=lambda s: (index[stops[s].edge_id], stops[s].end_m))
    return replace(line, stops=tuple(ordered))

