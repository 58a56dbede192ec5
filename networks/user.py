"""User networks taken as they are: a SUMO net, its trainStops and a small line description.

A folder (``networks/<name>/`` or anywhere) holds ``<name>.net.xml``, an additional file with the
``trainStop``s (``<name>.add.xml`` unless the description names another) and ``line.toml``; a
study may give the same description as a table instead of the file::

    name = "example_user_line"              # optional: the folder's name
    net_file = "example_user_line.net.xml"  # optional, relative to the folder: <name>.net.xml
    additional_file = "example_user_line.add.xml"   # optional: <name>.add.xml
    mas_mps = 22.352                        # optional: the highest lane speed on the routes

    [directions.up]                         # one table per running direction, any names
    route = ["up_00", "up_01", "up_02", "up_exit"]   # edge ids in running order
    stops = ["up_st01", "up_st02", "up_st03"]        # optional: trainStops served, running order
    dwell_s = [30.0, 30.0, 30.0]            # optional, one per stop (else the study's dwell)

Instead of ``directions``, a folder with netconvert's public-transport lines (``--ptline-output``)
may name the lines to run::

    ptlines_file = "ptlines.xml"            # optional: ptlines.xml
    lines = ["RE 70"]                       # the ptLines' line refs (or names)

Each line's directions are derived from its ptLines by networks.ptline_lines (broken routes
bridged on the net, rings cut, stops placed, a direction with no ptLine of its own run over
the other's track the other way where the net allows); one line runs as ``up`` and ``down``,
several as ``<line>_up``, ``<line>_down`` (the line's ref with other characters as ``_``).
What the derivation left out or guessed is in ``UserLine.notes``, which ``validate`` and ``run``
print and the report lists.

Nothing is built: ``user_network`` references the files in place (no netconvert), and
``networks.trackdb.track_database`` derives each direction's track database from them. Every
route edge must have one lane (one track per direction). The trains' SUMO vehicle class is the
first of ``networks.track_graph.RAIL_CLASSES`` that every route lane allows ("rail", else
"rail_urban", ..., "tram"). Stops may be busStops too (older netconvert OSM imports write rail
stations as those). ``digest`` hashes the files and the description, so a run keyed on the line
changes when either does.

>>> line = load_user_line(EXAMPLE_FOLDER)
>>> line.name, [d.name for d in line.directions], line.mas_mps, line.vclass
('example_user_line', ['up', 'down'], 22.352, 'rail')
>>> user_network(line).stops["up"]
('up_st01', 'up_st02', 'up_st03')
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final
from xml.etree.ElementTree import ParseError
from xml.sax import SAXException

import sumolib

from networks.build import BuiltNetwork
from networks.ptline_lines import DerivedLine, derived_line, ptline_groups
from networks.ptlines import read_stops
from networks.track_graph import RAIL_CLASSES
from networks.trackdb import track_database

__all__ = [
    "EXAMPLE_FOLDER",
    "LINE_FILE",
    "UserDirection",
    "UserLine",
    "load_user_line",
    "user_network",
]

LINE_FILE: Final = "line.toml"
EXAMPLE_FOLDER: Final = Path(__file__).resolve().parent / "example_user_line"
_TOP_KEYS: Final = frozenset(
    {"name", "net_file", "additional_file", "mas_mps", "directions", "ptlines_file", "lines"})
PTLINES_FILE: Final = "ptlines.xml"
_DIRECTION_KEYS: Final = frozenset({"route", "stops", "dwell_s"})


@dataclass(frozen=True, slots=True)
class UserDirection:
    """One running direction: its route, and the trainStops it serves with their dwells."""

    name: str
    route: tuple[str, ...]
    stops: tuple[str, ...] | None = None  # None: every trainStop on the route
    dwell_s: tuple[float, ...] | None = None  # None: the study's dwell at every stop

    def __post_init__(self) -> None:
        if not self.name or not self.route:
            raise ValueError("a direction needs a name and a non-empty route")
        if self.dwell_s is not None and (
            self.stops is None or len(self.dwell_s) != len(self.stops)
        ):
            raise ValueError(f"{self.name}: dwell_s needs stops, one dwell per stop")
        if any(not (math.isfinite(d) and d >= 0.0) for d in self.dwell_s or ()):
            raise ValueError(f"{self.name}: a dwell must be finite and >= 0 s")


@dataclass(frozen=True, slots=True)
class UserLine:
    """A user network and its line description, resolved (files absolute, MAS and the trains'
    SUMO vehicle class known)."""

    name: str
    net_file: Path
    additional_file: Path
    directions: tuple[UserDirection, ...]
    mas_mps: float
    digest: str
    vclass: str = "rail"
    notes: tuple[str, ...] = ()  # what deriving the directions from ptLines left out or guessed

    def __post_init__(self) -> None:
        names = [d.name for d in self.directions]
        if not names or len(set(names)) != len(names):
            raise ValueError("a line needs one or more directions with distinct names")
        if not (math.isfinite(self.mas_mps) and self.mas_mps > 0.0):
            raise ValueError(f"mas_mps must be positive and finite, got {self.mas_mps}")
        if self.vclass not in RAIL_CLASSES:
            raise ValueError(f"vclass must be one of {list(RAIL_CLASSES)}, got {self.vclass!r}")

    @property
    def routes(self) -> dict[str, tuple[str, ...]]:
        """Direction -> edge ids in running order."""
        return {d.name: d.route for d in self.directions}


def _fail(where: str, problem: str) -> ValueError:
    return ValueError(f"{where}: {problem}")


def _ids(where: str, value: object) -> tuple[str, ...]:
    if not (isinstance(value, list) and value and all(isinstance(v, str) and v for v in value)):
        raise _fail(where, "must be a non-empty list of ids")
    return tuple(value)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _dwells(where: str, value: object) -> tuple[float, ...]:
    if not isinstance(value, list) or not all(_is_number(v) for v in value):
        raise _fail(where, "must be a list of seconds")
    return tuple(float(v) for v in value)


def _direction(where: str, name: str, table: object) -> UserDirection:
    if not isinstance(table, Mapping):
        raise _fail(where, "must be a table with route, stops, dwell_s")
    unknown = sorted(set(table) - _DIRECTION_KEYS)
    if unknown:
        raise _fail(where, f"unknown keys {unknown}")
    if "route" not in table:
        raise _fail(where, "needs route (edge ids in running order)")
    stops = _ids(f"{where}.stops", table["stops"]) if "stops" in table else None
    dwell = _dwells(f"{where}.dwell_s", table["dwell_s"]) if "dwell_s" in table else None
    try:
        return UserDirection(name, _ids(f"{where}.route", table["route"]), stops, dwell)
    except ValueError as err:
        raise _fail(where, str(err)) from None


def _file(folder: Path, where: str, value: object, default: str) -> Path:
    if not isinstance(value, str | None):
        raise _fail(where, "must be a file name")
    path = folder / (value or default)
    if not path.is_file():
        raise _fail(where, f"no file {path}")
    return path.resolve()


#: What sumolib raises on a file that is not what it should be (not XML, another kind of file,
#: references to what the net lacks).
_UNREADABLE: Final = (OSError, ValueError, KeyError, IndexError, AttributeError, TypeError,
                      SAXException, ParseError)


def _read_net(net_file: Path) -> Any:
    """The SUMO net (sumolib); ValueError naming the file when it is not one."""
    try:
        sumo_net = sumolib.net.readNet(str(net_file))
    except _UNREADABLE as exc:
        raise _fail(net_file.name, f"not a SUMO net ({_first_line(exc)})") from None
    if not sumo_net.getEdges():
        raise _fail(net_file.name, "not a SUMO net (no edges)")
    return sumo_net


def _read_stops(sumo_net: Any, add_file: Path) -> dict[str, Any]:
    """The trainStops and busStops of the additional file; ValueError naming the file when it
    is not one of this net."""
    try:
        return read_stops(sumo_net, add_file)
    except _UNREADABLE as exc:
        raise _fail(add_file.name, f"not an additional file of stops on this net "
                    f"({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    return (str(exc).splitlines() or [type(exc).__name__])[0][:120]


def _route_edges(sumo_net: Any, net_file: Path, directions: tuple[UserDirection, ...]
                 ) -> list[Any]:
    """The sumolib edges of every route (ValueError naming those the network lacks)."""
    edges = sorted({e for d in directions for e in d.route})
    missing = [e for e in edges if not sumo_net.hasEdge(e)]
    if missing:
        raise ValueError(f"{net_file.name}: route edges {missing} are not in the network")
    return [sumo_net.getEdge(e) for e in edges]


def _highest_speed_mps(edges: list[Any]) -> float:
    return max(float(e.getSpeed()) for e in edges)


def _vclass(net_file: Path, edges: list[Any]) -> str:
    """The first rail vehicle class every route lane allows; else ValueError naming the
    route edges that forbid the class most of them allow."""
    forbidding = {c: [e.getID() for e in edges if not all(lane.allows(c) for lane in e.getLanes())]
                  for c in RAIL_CLASSES}
    for vclass in RAIL_CLASSES:
        if not forbidding[vclass]:
            return vclass
    best = min(RAIL_CLASSES, key=lambda c: len(forbidding[c]))
    raise ValueError(f"{net_file.name}: no rail vehicle class is allowed on every route edge: "
                     f"edge(s) {forbidding[best][:3]} forbid {best!r}, which the other route "
                     "edges allow")


def _digest(paths: tuple[Path, ...], description: Mapping[str, Any]) -> str:
    digest = hashlib.sha256(repr(sorted(description.items())).encode("utf-8"))
    for path in paths:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def load_user_line(folder: Path, description: Mapping[str, Any] | None = None) -> UserLine:
    """The user line in ``folder`` (a folder, or its ``line.toml``); ValueError names the key.

    ``description`` is the content of ``line.toml`` given by a study instead of the file.
    """
    folder = Path(folder)
    if folder.is_file():
        folder, source = folder.parent, folder.name
    else:
        source = LINE_FILE
    if description is None:
        try:
            description = tomllib.loads((folder / source).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise _fail(str(folder / source), str(err)) from None
    unknown = sorted(set(description) - _TOP_KEYS)
    if unknown:
        raise _fail(source, f"unknown keys {unknown}")
    name = description.get("name", folder.resolve().name)
    if not isinstance(name, str) or not name:
        raise _fail(f"{source}: name", "must be a non-empty string")
    net_file = _file(folder, f"{source}: net_file", description.get("net_file"), f"{name}.net.xml")
    add_file = _file(
        folder, f"{source}: additional_file", description.get("additional_file"), f"{name}.add.xml"
    )
    sumo_net = _read_net(net_file)
    _read_stops(sumo_net, add_file)
    if "lines" in description:
        ptlines_file = _file(folder, f"{source}: ptlines_file", description.get("ptlines_file"),
                             PTLINES_FILE)
        directions, notes = _from_ptlines(source, description, sumo_net, add_file, ptlines_file)
        files: tuple[Path, ...] = (net_file, add_file, ptlines_file)
    else:
        directions, notes, files = _written(source, description), (), (net_file, add_file)
    mas = description.get("mas_mps")
    if mas is not None and not (_is_number(mas) and mas > 0):
        raise _fail(f"{source}: mas_mps", "must be a positive speed in m/s")
    edges = _route_edges(sumo_net, net_file, directions)
    mas_mps = float(mas) if mas is not None else _highest_speed_mps(edges)
    return UserLine(name, net_file, add_file, directions, mas_mps, _digest(files, description),
                    _vclass(net_file, edges), notes)


def _written(source: str, description: Mapping[str, Any]) -> tuple[UserDirection, ...]:
    """The ``[directions]`` tables as written."""
    if "ptlines_file" in description:
        raise _fail(f"{source}: ptlines_file", "needs lines (the ptLines' line refs to run)")
    tables = description.get("directions")
    if not isinstance(tables, Mapping) or not tables:
        raise _fail(f"{source}: directions", "needs one table per running direction (or give "
                    "lines and ptlines_file)")
    return tuple(_direction(f"{source}: directions.{d}", d, t) for d, t in tables.items())


def _from_ptlines(source: str, description: Mapping[str, Any], sumo_net: Any, add_file: Path,
                  ptlines_file: Path) -> tuple[tuple[UserDirection, ...], tuple[str, ...]]:
    """The directions of the ``lines`` named, derived from their ptLines, and the notes."""
    if "directions" in description:
        raise _fail(f"{source}: lines", "give lines or directions, not both")
    wanted = _ids(f"{source}: lines", description["lines"])
    stops = _read_stops(sumo_net, add_file)
    try:
        groups = ptline_groups(ptlines_file)
    except _UNREADABLE as exc:
        raise _fail(f"{ptlines_file.name}", f"not a ptLine file of this net ({exc})") from None
    lines = []
    for name in wanted:
        key = next((k for k, g in groups.items() if name == k or name in (p.name for p in g)),
                   None)
        if key is None:
            raise _fail(f"{source}: lines", f"{name!r} is not a line of {ptlines_file.name}: "
                        f"it has {', '.join(sorted(groups)) or 'none'}")
        line = derived_line(sumo_net, stops, key, groups[key])
        if line is None:
            raise _fail(f"{source}: lines", f"{name!r}: no ptLine of it makes a route with a "
                        "stop on this net")
        lines.append(line)
    return _directions_of(lines), tuple(
        f"{line.slug}: {note}" for line in lines for note in line.notes)


def _directions_of(lines: list[DerivedLine]) -> tuple[UserDirection, ...]:
    """One line's directions as up, down; several lines' as <slug>_up, <slug>_down."""
    return tuple(
        UserDirection(d if len(lines) == 1 else f"{line.slug}_{d}", r.route, r.stops)
        for line in lines for d, r in line.directions.items())


def user_network(line: UserLine, *, check: bool = True) -> BuiltNetwork:
    """The line as a ``BuiltNetwork`` on its own files (no netconvert, nothing copied).

    With ``check`` every direction's track database is derived once, so a route that does not
    connect or a stop off the route or out of order raises ValueError here.
    """
    net = BuiltNetwork(
        line.net_file,
        line.additional_file,
        line.routes,
        None,
        cache_hit=True,
        stops={d.name: d.stops for d in line.directions if d.stops is not None},
        stop_dwell_s={
            stop: dwell_s
            for d in line.directions
            for stop, dwell_s in zip(d.stops or (), d.dwell_s or (), strict=False)
        },
        vclass=line.vclass,
    )
    if check:
        for d in line.directions:
            try:
                track_database(net, d.name)
            except ValueError as err:
                raise ValueError(f"{line.name}: directions.{d.name}: {err}") from None
    return net
