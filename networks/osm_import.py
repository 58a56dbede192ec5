"""An OSM file to a user-network folder in one step (``capacity import-osm``).

1. **netconvert** (SUMO's own OSM import) with the railway options of SUMO's own OSM railway
   tests (``OSM_OPTIONS``): topology repair (``--railway.topology.repair``: track made
   bidirectional where the public-transport lines' stops, switches approached both ways and
   buffer stops need it to connect: netconvert's NBRailwayTopologyAnalyzer), OSM's rail
   signals as ``rail_signal`` nodes (netconvert's default), junction-internal lanes (its
   default too), the stops (``--ptstop-output``, trainStops) and the public-transport lines
   (``--ptline-output``): ``net.net.xml``, ``stops.add.xml`` and ``ptlines.xml``.
2. **Lines.** The ptLines are grouped by their ``line`` (the route's ``ref``, else its name):
   the first two of a group are its ``up`` and ``down`` directions; a line with one ptLine runs
   ``down`` the other way over the same tracks where every edge has a bidi partner
   (networks.ptlines.reversed_line), else ``up`` alone; a ``down`` over any of ``up``'s edges
   the same way (a line the import left one-way) is left out.  Each ptLine becomes a runnable
   route by networks.ptlines.ptline_route (gaps bridged on the net, rings cut, stops placed); a
   direction that keeps no stop, or whose route cannot be made, is left out and said so.
3. **Files**, per line: ``<line>.line.toml`` (networks.user, the folder's net and stops) and
   ``<line>.study.toml``, a small study of it both ways (fixed block on the net's signals and
   moving block, worst-case SBD, 3 trains each way, the generic EMU: edit it for the line's
   own trains), scanning headways and offsets where the directions share track.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final

import sumolib

from networks.ptlines import (
    LineRoute,
    PtLine,
    Stop,
    line_toml,
    ptline_route,
    read_ptlines,
    read_stops,
    reversed_line,
)

__all__ = ["ImportedLine", "import_osm"]

NET_FILE: Final = "net.net.xml"
STOPS_FILE: Final = "stops.add.xml"
PTLINES_FILE: Final = "ptlines.xml"
OSM_OPTIONS: Final = ("--railway.topology.repair",)
#: A line's route starts this far behind its first stop where the net has the track
#: (networks.ptlines.ptline_route ``entry_m``): room for a train to be inserted there.
ENTRY_M: Final = 250.0
#: A first stop with less track than this behind it on the route is not served: no room to
#: insert the study's train there (the generic EMU is 97 m long).
ROOM_M: Final = 100.0
STUDY_TEMPLATE: Final = """\
# {title}: an OSM import (capacity import-osm) as a user network, both ways.
# The trains are the generic EMU of the library: give the line's own (docs/reference/study-file.md).
name = "{slug}"

[network]
name = "user"
folder = "{slug}.line.toml"

[rolling_stock]
name = "emu"

[timetable]
trains_per_direction = 3
dwell_s = 30.0
directions = {directions}

{fixed_block}[[schemes]]
type = "moving-block-worst-case"

[sweep]
{sweep}resolution_s = 10.0
"""
BISECTION: Final = "coarse_headways_s = [60.0, 120.0, 240.0, 480.0, 960.0]\n"
#: Both ways over the same track: where they pass moves with the headway and the offset
#: between the directions (docs/models/headway-search.md), so the search scans both.
SCAN: Final = ('search = "scan"  # both directions share track\n'
               "scan_from_s = 120.0\nscan_to_s = 1200.0\nscan_step_s = 120.0\n")


FIXED_BLOCK: Final = '[[schemes]]\ntype = "fixed-block"\n\n'
NO_SIGNALS: Final = "# no fixed-block scheme: the net has no rail signals\n\n"


@dataclass(frozen=True, slots=True)
class ImportedLine:
    """One line written: its file stem, title, directions, and what was left out and why."""

    slug: str
    title: str
    directions: dict[str, LineRoute]
    notes: tuple[str, ...] = ()

    def summary(self) -> str:
        """``S42 (S42: Ring ...): up 37.00 km, 27 stops; down ...``"""
        parts = [f"{name} {d.length_m / 1000:.2f} km, {len(d.stops)} stops"
                 for name, d in self.directions.items()]
        notes = "".join(f"\n    {n}" for n in self.notes)
        return f"{self.slug} ({self.title}): {'; '.join(parts)}{notes}"


def import_osm(osm_file: Path, out: Path, only: Sequence[str] = ()) -> list[ImportedLine]:
    """Import ``osm_file`` into the folder ``out`` (module docstring); ``only``: the lines to
    keep, by ``line`` ref or name (none: every line).  ValueError: netconvert refused the file,
    or no line could be made (nothing is written then)."""
    with tempfile.TemporaryDirectory(prefix="import-osm-") as tmp_name:
        tmp = Path(tmp_name)
        _netconvert(osm_file, tmp)
        net = sumolib.net.readNet(str(tmp / NET_FILE))
        if not ((tmp / STOPS_FILE).is_file() and (tmp / PTLINES_FILE).is_file()):
            raise ValueError("netconvert found no public-transport line or stop in it")
        stops = read_stops(net, tmp / STOPS_FILE)
        groups = _groups(tmp / PTLINES_FILE, only)
        lines = [line for key, ptlines in groups.items()
                 if (line := _line(net, stops, key, ptlines)) is not None]
        if not lines:
            raise ValueError(f"no line with a stop could be made from its "
                             f"{sum(len(g) for g in groups.values())} ptLine(s)")
        out.mkdir(parents=True, exist_ok=True)
        for name in (NET_FILE, STOPS_FILE, PTLINES_FILE):
            shutil.move(tmp / name, out / name)
    signalled = any(n.getType() == "rail_signal" for n in net.getNodes())
    for line in lines:
        _write(out, net, line, signalled)
    return lines


def _netconvert(osm_file: Path, out: Path) -> None:
    command = [sumolib.checkBinary("netconvert"), "--osm-files", str(osm_file),
               "-o", str(out / NET_FILE), "--ptstop-output", str(out / STOPS_FILE),
               "--ptline-output", str(out / PTLINES_FILE), *OSM_OPTIONS]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        first = next((ln for ln in result.stderr.splitlines() if ln.strip()), "no message")
        raise ValueError(f"netconvert refused it: {first}")


def _groups(ptlines_file: Path, only: Sequence[str]) -> dict[str, list[PtLine]]:
    """The ptLines by line (``line`` ref, else name), file order; only the ``only`` ones."""
    groups: dict[str, list[PtLine]] = {}
    for ptline in read_ptlines(ptlines_file):
        key = ptline.line or ptline.name or ptline.ptline_id
        if not only or key in only or ptline.name in only:
            groups.setdefault(key, []).append(ptline)
    return groups


def _line(net: Any, stops: dict[str, Stop], key: str, ptlines: list[PtLine]
          ) -> ImportedLine | None:
    """The line's directions from its ptLines (module docstring, 2), or None."""
    notes: list[str] = []
    directions: dict[str, LineRoute] = {}
    for name, ptline in zip(("up", "down"), ptlines, strict=False):
        try:
            route = _in_running_order(stops, _route(net, stops, ptline))
        except ValueError as exc:
            notes.append(f"{name}: ptLine {ptline.ptline_id} left out: {exc}")
            continue
        route, dropped = _with_room(net, stops, route)
        if dropped:
            notes.append(f"{name}: its first stop(s) {', '.join(dropped)} have less than "
                         f"{ROOM_M:g} m of track behind them for a train: not served")
        if route.skipped:
            notes.append(f"{name}: ptLine {ptline.ptline_id}'s stops {', '.join(route.skipped)} "
                         "are not on its route: left out")
        if route.stops:
            directions[name] = route
        else:
            notes.append(f"{name}: ptLine {ptline.ptline_id} keeps no stop: left out")
    if len(ptlines) == 1 and "up" in directions:
        try:
            directions["down"] = reversed_line(net, stops, directions["up"], ptlines[0].vclass)
            notes.append("down: up the other way over the same tracks (one ptLine)")
        except ValueError as exc:
            notes.append(f"down: none ({exc})")
    if "up" not in directions:
        return None
    down = directions.get("down")
    if down is not None and set(down.route) & set(directions["up"].route):
        del directions["down"]
        notes.append("down: left out, it runs the same way as up over the same edges (the "
                     "import left the line one-way there)")
    title = ptlines[0].name or key
    return ImportedLine(_slug(key), title, directions, tuple(notes))


def _route(net: Any, stops: dict[str, Stop], ptline: PtLine) -> LineRoute:
    """The ptLine's route ``ENTRY_M`` behind its first stop where the net allows, else as
    the ptLine has it."""
    try:
        return ptline_route(net, stops, ptline, entry_m=ENTRY_M)
    except ValueError:
        return ptline_route(net, stops, ptline)


def _with_room(net: Any, stops: dict[str, Stop], line: LineRoute
               ) -> tuple[LineRoute, tuple[str, ...]]:
    """The line from its first stop with ``ROOM_M`` of its route behind it (a train is
    inserted standing at its first stop), and the stops left out before it."""
    start_m, behind = 0.0, {}
    for edge in line.route:
        behind[edge] = start_m
        start_m += net.getEdge(edge).getLength()
    kept = list(line.stops)
    while len(kept) > 1 and behind[stops[kept[0]].edge_id] + stops[kept[0]].end_m < ROOM_M:
        kept.pop(0)
    dropped = line.stops[:len(line.stops) - len(kept)]
    return replace(line, stops=tuple(kept)), dropped


def _in_running_order(stops: dict[str, Stop], line: LineRoute) -> LineRoute:
    """The line with its stops in running order along its route (a ptLine may list a
    station's stops out of order where the import placed them on other platforms)."""
    index = {edge: k for k, edge in enumerate(line.route)}
    ordered = sorted(line.stops, key=lambda s: (index[stops[s].edge_id], stops[s].end_m))
    return replace(line, stops=tuple(ordered))


def _slug(key: str) -> str:
    """A file stem from a line's ref: letters, digits, ``-`` and ``_`` (``line`` if none)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", key).strip("_") or "line"


def _write(out: Path, net: Any, line: ImportedLine, signalled: bool) -> None:
    comment = (f"{line.title}: written by capacity import-osm from {PTLINES_FILE} "
               "(networks.ptlines).\n" + "\n".join(line.notes))
    (out / f"{line.slug}.line.toml").write_text(
        line_toml(line.directions, net_file=NET_FILE, additional_file=STOPS_FILE,
                  comment=comment), encoding="utf-8")
    directions = "[" + ", ".join(f'"{d}"' for d in line.directions) + "]"
    title = line.title.replace("\n", " ")
    fixed_block = FIXED_BLOCK if signalled else NO_SIGNALS
    sweep = SCAN if _share_track(net, line) else BISECTION
    (out / f"{line.slug}.study.toml").write_text(
        STUDY_TEMPLATE.format(title=title, slug=line.slug, directions=directions,
                              fixed_block=fixed_block, sweep=sweep), encoding="utf-8")


def _share_track(net: Any, line: ImportedLine) -> bool:
    """Whether the line's down direction runs over a bidi partner of one of up's edges."""
    down = line.directions.get("down")
    if down is None:
        return False
    partners = {b.getID() for e in line.directions["up"].route
                if (b := net.getEdge(e).getBidi()) is not None}
    return bool(partners & set(down.route))
