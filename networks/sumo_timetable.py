"""A SUMO route file (``.rou.xml``) read as a timetable: its vehicles, flows expanded, each
with its route's edges, its departure and its stops (parsed by sumolib.xml.parse).

What is read follows SUMO's definitions (sumo.dlr.de/docs, "Definition of Vehicles, Vehicle
Types, and Routes"; the flow rules of ``SUMOVehicleParserHelper::parseFlowAttributes``; the
stop time offsets of ``MSBaseVehicle::addStops``):

- ``<vehicle id depart type route>``: the route by id (a ``<route id edges>`` of the file) or
  as a child ``<route edges>``; ``depart`` in seconds; no ``type``: SUMO's ``DEFAULT_VEHTYPE``;
- ``<flow id begin end period|vehsPerHour|perHour number ...>``: vehicles ``<id>.<k>``, k from
  0, departing at begin + k * period (``begin`` 0 unless given); the period is ``period``,
  3600 / ``vehsPerHour``, or, with ``number`` alone, (end - begin) / number; without
  ``number``, as many as depart before ``end`` (ceil((end - begin) / period)); ``end`` is
  begin + 24 h unless given (with a period and a number: no end);
- ``<stop busStop|trainStop duration until arrival>``, children of a vehicle, a flow or a
  route: a flow's k-th vehicle has its own stops' ``until`` and ``arrival`` shifted by
  k * period, and a route's stops are relative to the departure (SUMO adds ``depart``); a
  route's stops come before the vehicle's own;
- ``<vType id>``: only its id (the study maps it to a train; its physics are ignored).

Refused, each a RouteFileError naming the element and attribute: not XML, a root other than
``<routes>``, any other element (trips, persons, distributions), a route id the file lacks,
from/to instead of a route, a repeated route, a time that is not a number of seconds >= 0,
random flows (``probability``, ``period="exp(...)"``), a stop not at a busStop or trainStop,
a waypoint, a triggered stop or one with neither ``duration`` nor ``until`` (SUMO would wait
for persons), duplicate vehicle ids, no vehicles, more than ``MAX_VEHICLES``.

>>> vehicles = read_route_file(EXAMPLE_ROUTE_FILE)
>>> len(vehicles), vehicles[0].vehicle_id, vehicles[0].type_id, vehicles[0].stops[1].until_s
(10, 'up.0', 'emu', 125.0)
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import sumolib

__all__ = [
    "DEFAULT_VEHTYPE",
    "EXAMPLE_ROUTE_FILE",
    "MAX_VEHICLES",
    "RouteFileError",
    "RouteStop",
    "RouteVehicle",
    "read_route_file",
]

#: The most vehicles a route file may give (after expanding its flows).
MAX_VEHICLES: Final = 10_000
#: SUMO's type of a vehicle that names none.
DEFAULT_VEHTYPE: Final = "DEFAULT_VEHTYPE"
#: A flow without ``end`` (and not ended by a number) runs 24 h, as in SUMO.
FLOW_DEFAULT_S: Final = 24 * 3600.0
EXAMPLE_ROUTE_FILE: Final = (Path(__file__).resolve().parent.parent / "studies"
                             / "sumo_timetable.rou.xml")
_READ: Final = ("vType", "route", "vehicle", "flow")
_RATES: Final = ("vehsPerHour", "perHour")


class RouteFileError(ValueError):
    """A route file that cannot be a timetable: where (element and attribute), and why."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f"{where}: {problem}")
        self.where = where
        self.problem = problem


@dataclass(frozen=True, slots=True)
class RouteStop:
    """One ``<stop>``: its busStop/trainStop and its times (s from the simulation's start,
    SUMO's offsets applied); None where the file gives none."""

    stop_id: str
    duration_s: float | None = None
    until_s: float | None = None
    arrival_s: float | None = None

    def __post_init__(self) -> None:
        if not self.stop_id:
            raise ValueError("a stop needs a stop id")


@dataclass(frozen=True, slots=True)
class RouteVehicle:
    """One vehicle of the file (a flow's: one of its instances); ``element`` says where the
    file defines it, for messages (``vehicle 'x'``, ``flow 'f' (vehicle 'f.2')``)."""

    vehicle_id: str
    type_id: str
    depart_s: float
    edges: tuple[str, ...]
    stops: tuple[RouteStop, ...]
    element: str

    def __post_init__(self) -> None:
        if not self.edges or not (math.isfinite(self.depart_s) and self.depart_s >= 0.0):
            raise ValueError(f"{self.element}: a vehicle needs edges and a departure >= 0")


@dataclass(frozen=True, slots=True)
class _Route:
    edges: tuple[str, ...]
    stops: tuple[RouteStop, ...]  # times relative to the departure


def read_route_file(path: Path) -> tuple[RouteVehicle, ...]:
    """The file's vehicles in order of departure (then id); RouteFileError if it cannot be a
    timetable (the module docstring)."""
    root = _root(path)
    children = [c for c in root.getChildList() if not c.isComment()]
    for child in children:
        if child.name not in _READ:
            raise RouteFileError(f"<{child.name}>", "not read here: a timetable is vehicles and "
                                 f"flows with their routes and vTypes ({', '.join(_READ)})")
    routes = dict(_named_route(c) for c in children if c.name == "route")
    vehicles: list[RouteVehicle] = []
    for child in children:
        if child.name in ("vehicle", "flow"):
            vehicles.extend(_vehicles(child, routes, MAX_VEHICLES - len(vehicles)))
    if not vehicles:
        raise RouteFileError("<routes>", "no vehicles or flows")
    _check_unique(vehicles)
    return tuple(sorted(vehicles, key=lambda v: (v.depart_s, v.vehicle_id)))


def _root(path: Path) -> Any:
    """The root element (a sumolib compound object with its whole tree)."""
    try:
        roots = list(sumolib.xml.parse(str(path), outputLevel=0))
    except ET.ParseError as exc:
        raise RouteFileError("XML", f"not a readable XML file: {exc}") from None
    except OSError as exc:
        raise RouteFileError("file", f"cannot read it: {exc.strerror or exc}") from None
    if len(roots) != 1 or roots[0].name != "routes":
        name = roots[0].name if roots else "none"
        raise RouteFileError(f"<{name}>", "the root element must be <routes>")
    return roots[0]


def _attrs(element: Any) -> dict[str, str]:
    """An element's attributes by their names in the file (sumolib renames ``from``)."""
    return {("from" if k == "attr_from" else k): v for k, v in element.getAttributes()}


def _children(element: Any, name: str) -> list[Any]:
    return [c for c in element.getChildList() if not c.isComment() and c.name == name]


def _named_route(element: Any) -> tuple[str, _Route]:
    route_id = _attrs(element).get("id")
    if not route_id:
        raise RouteFileError("<route>", "a route outside a vehicle needs an id")
    return route_id, _route(element, f"route {route_id!r}")


def _route(element: Any, where: str) -> _Route:
    attrs = _attrs(element)
    edges = tuple(attrs.get("edges", "").split())
    if not edges:
        raise RouteFileError(f"{where} edges", "needs the route's edge ids")
    if float(_number(attrs, "repeat", where) or 0.0) > 0.0:
        raise RouteFileError(f"{where} repeat", "repeated routes are not read here; write "
                             "each trip as a vehicle or a flow")
    return _Route(edges, _stops(element, where))


def _number(attrs: Mapping[str, str], key: str, where: str) -> float | None:
    """A time or count attribute: a finite number >= 0 (None if absent)."""
    if key not in attrs:
        return None
    try:
        value = float(attrs[key])
    except ValueError:
        raise RouteFileError(f"{where} {key}", f"{attrs[key]!r} is not a number (of seconds)"
                             ) from None
    if not (math.isfinite(value) and value >= 0.0):
        raise RouteFileError(f"{where} {key}", f"must be finite and >= 0, not {attrs[key]!r}")
    return value


def _stops(element: Any, where: str) -> tuple[RouteStop, ...]:
    return tuple(_stop(s, f"{where} stop[{k}]") for k, s in enumerate(_children(element, "stop")))


def _stop(element: Any, where: str) -> RouteStop:
    attrs = _attrs(element)
    places = [attrs[k] for k in ("busStop", "trainStop") if k in attrs]
    if len(places) != 1:
        raise RouteFileError(where, "a stop names one busStop or trainStop (a stop of the "
                             "line), not a lane, an edge or another stopping place")
    if "speed" in attrs:
        raise RouteFileError(f"{where} speed", "a waypoint is not a stop")
    if attrs.get("triggered", "false").lower() not in ("false", "0"):
        raise RouteFileError(f"{where} triggered", "a triggered stop waits for persons")
    duration_s = _number(attrs, "duration", where)
    until_s = _number(attrs, "until", where)
    if duration_s is None and until_s is None:
        raise RouteFileError(where, "needs duration or until (without either SUMO makes it a "
                             "triggered stop, waiting for persons)")
    return RouteStop(places[0], duration_s, until_s, _number(attrs, "arrival", where))


def _shifted(stop: RouteStop, offset_s: float) -> RouteStop:
    def shift(t: float | None) -> float | None:
        return None if t is None else t + offset_s
    return RouteStop(stop.stop_id, stop.duration_s, shift(stop.until_s), shift(stop.arrival_s))


def _vehicles(element: Any, routes: Mapping[str, _Route], room: int) -> Iterator[RouteVehicle]:
    """A vehicle, or a flow's vehicles (at most ``room`` of them, else RouteFileError)."""
    attrs = _attrs(element)
    vehicle_id = attrs.get("id")
    if not vehicle_id:
        raise RouteFileError(f"<{element.name}>", "needs an id")
    where = f"{element.name} {vehicle_id!r}"
    route = _route_of(element, attrs, routes, where)
    type_id = attrs.get("type", DEFAULT_VEHTYPE)
    own = _stops(element, where)
    if element.name == "vehicle":
        departs: list[tuple[str, float, float]] = [(vehicle_id, _depart(attrs, where), 0.0)]
    else:
        departs = _flow_departs(attrs, where, vehicle_id)
    if len(departs) > room:
        raise RouteFileError(where, f"the file gives more than {MAX_VEHICLES} vehicles")
    for name, depart_s, offset_s in departs:
        stops = (*(_shifted(s, depart_s) for s in route.stops),
                 *(_shifted(s, offset_s) for s in own))
        label = where if element.name == "vehicle" else f"{where} (vehicle {name!r})"
        yield RouteVehicle(name, type_id, depart_s, route.edges, stops, label)


def _depart(attrs: Mapping[str, str], where: str) -> float:
    depart_s = _number(attrs, "depart", where)
    if depart_s is None:
        raise RouteFileError(f"{where} depart", "needs its departure time in s")
    return depart_s


def _route_of(element: Any, attrs: Mapping[str, str], routes: Mapping[str, _Route],
              where: str) -> _Route:
    inline = _children(element, "route")
    if "route" in attrs and inline:
        raise RouteFileError(f"{where} route", "give the route by id or as a child, not both")
    if inline:
        return _route(inline[0], f"{where} route")
    if "route" in attrs:
        if attrs["route"] not in routes:
            raise RouteFileError(f"{where} route", f"no <route id={attrs['route']!r}> in the "
                                 "file")
        return routes[attrs["route"]]
    given = [k for k in ("from", "to", "via") if k in attrs]
    how = f" ({'/'.join(given)} need routing, which is not done here)" if given else ""
    raise RouteFileError(f"{where} route", f"needs a route: route=\"id\" or a <route edges> "
                         f"child{how}")


def _flow_departs(attrs: Mapping[str, str], where: str, flow_id: str
                  ) -> list[tuple[str, float, float]]:
    """A flow's vehicles: (id, depart s, offset of its own stops' times s), SUMO's rules."""
    if "probability" in attrs or attrs.get("period", "").startswith("exp("):
        raise RouteFileError(where, "a random flow (probability, period=\"exp(...)\") is not a "
                             "timetable; give period, vehsPerHour or number")
    rates = [k for k in ("period", *_RATES) if k in attrs]
    if len(rates) > 1:
        raise RouteFileError(where, f"give at most one of {', '.join(rates)}")
    if rates and "end" in attrs and "number" in attrs:
        raise RouteFileError(where, f"with {rates[0]} give end or number, not both")
    if not rates and "number" not in attrs:
        raise RouteFileError(where, "needs period, vehsPerHour or number")
    begin_s = _number(attrs, "begin", where) or 0.0
    period_s = _period_s(attrs, rates, where)
    end_s = _number(attrs, "end", where)
    if end_s is None:
        end_s = math.inf if rates and "number" in attrs else begin_s + FLOW_DEFAULT_S
    if end_s < begin_s:
        raise RouteFileError(f"{where} end", "the flow ends before it begins")
    count = _count(attrs, where, begin_s, end_s, period_s)
    if count and period_s is None:
        period_s = (end_s - begin_s) / count
    step_s = period_s or 0.0
    return [(f"{flow_id}.{k}", begin_s + k * step_s, k * step_s) for k in range(count)]


def _period_s(attrs: Mapping[str, str], rates: list[str], where: str) -> float | None:
    if not rates:
        return None
    value = _number(attrs, rates[0], where)
    if not value:
        raise RouteFileError(f"{where} {rates[0]}", "must be > 0")
    return value if rates[0] == "period" else 3600.0 / value


def _count(attrs: Mapping[str, str], where: str, begin_s: float, end_s: float,
           period_s: float | None) -> int:
    """The flow's number of vehicles (at most MAX_VEHICLES + 1: more is refused anyway)."""
    if "number" in attrs:
        number = _number(attrs, "number", where)
        if number is None or number != int(number):
            raise RouteFileError(f"{where} number", f"{attrs['number']!r} is not a whole number")
        return min(int(number), MAX_VEHICLES + 1)
    if period_s is None:
        raise RouteFileError(where, "needs period, vehsPerHour or number")
    return min(math.ceil((end_s - begin_s) / period_s), MAX_VEHICLES + 1)


def _check_unique(vehicles: list[RouteVehicle]) -> None:
    seen: dict[str, str] = {}
    for v in vehicles:
        if v.vehicle_id in seen:
            raise RouteFileError(v.element, f"vehicle id {v.vehicle_id!r} is also "
                                 f"{seen[v.vehicle_id]}'s")
        seen[v.vehicle_id] = v.element
