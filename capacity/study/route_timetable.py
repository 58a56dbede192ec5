"""``[timetable] route_file``: a SUMO route file (``.rou.xml``) as the study's given timetable.

networks.sumo_timetable reads the file as SUMO would (flows expanded, stop times offset); here
each of its vehicles becomes one ``[[timetable.departures]]`` entry of the loaded study
(capacity.study.load), so that it is run and judged as a timetable written inline is:

- **direction**: the study direction whose route (the user line's, ``line.toml``) the
  vehicle's edges equal, or contain as one contiguous run (say, from the first platform's
  edge to the last one's, without entry and exit tracks); an equal route wins over a
  containing one, two candidates of the same kind are refused;
- **train**: ``route_file_types[vType]``, else the vType id itself if it names a train as
  ``mix`` does ("rolling_stock", a ``[stocks]`` key, a library train); else refused, naming the
  vType (a vehicle without a type has SUMO's ``DEFAULT_VEHTYPE``, mapped like any other);
- **stops**: one ``<stop>`` at every stop of its direction, in running order (SUMO runs a
  train through a stop it has no ``<stop>`` for, while the study's trains stop at every one);
  its departure ``time_s`` from the first is max(depart + duration, until) of that stop (the
  train stands there from ``depart``); at each later stop ``arrival`` is its scheduled
  arrival, ``until`` its scheduled departure (it does not leave before) and ``duration`` its
  least dwell (else the line's); with ``stop_at_stations = false``, no stops at all;
- **name**: the vehicle's id.

Every refusal is one StudyError naming the route file and the element (or the study file and
the key).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from capacity.core.errors import StudyError
from capacity.study.schema import DepartureConfig, StopTimeConfig, Study, described_error
from networks.sumo_timetable import RouteFileError, RouteStop, RouteVehicle, read_route_file
from networks.trackdb import track_database
from networks.user import UserLine, load_user_line, user_network

__all__ = ["LineDirection", "stop_order_problem", "with_route_file"]


@dataclass(frozen=True, slots=True)
class LineDirection:
    """A direction of the line: its route's edges and the stops it serves, in running order."""

    name: str
    edges: tuple[str, ...]
    stops: tuple[str, ...]


def with_route_file(path: Path, study: Study) -> Study:
    """The study with its route file's vehicles as its departures (unchanged without one);
    ``study`` has its paths resolved already (capacity.study.load)."""
    timetable = study.timetable
    if timetable.route_file is None:
        return study
    key = "timetable.route_file"
    if timetable.departures:
        raise StudyError(str(path), key, "give route_file or departures, not both")
    if study.network.folder is None:
        raise StudyError(str(path), key, "the file's routes are matched to a user network's: "
                         'needs [network] name = "user" and folder')
    route_path = (path.parent / timetable.route_file).resolve()
    if not route_path.is_file():
        raise StudyError(str(path), key, f"no file {route_path}")
    try:
        vehicles = read_route_file(route_path)
    except RouteFileError as exc:
        raise StudyError(str(route_path), exc.where, exc.problem) from None
    _check_types_used(path, study, vehicles, route_path)
    directions = _line_directions(path, study)
    departures = tuple(_departure(route_path, study, v, directions) for v in vehicles)
    resolved = timetable.model_copy(update={"route_file": str(route_path),
                                            "departures": departures})
    return _revalidated(path, study.model_copy(update={"timetable": resolved}))


def _revalidated(path: Path, study: Study) -> Study:
    """The study checked again with its new trains (a [ptc] study's must be freight, ...)."""
    try:
        return Study.model_validate(study.model_dump())
    except ValidationError as exc:
        raise StudyError(str(path), *described_error(exc.errors()[0])) from None


def _line_directions(path: Path, study: Study) -> tuple[LineDirection, ...]:
    """The user line's directions with the stops each serves."""
    try:
        line: UserLine = load_user_line(Path(str(study.network.folder)))
        net = user_network(line, check=False)
        return tuple(LineDirection(d, net.routes[d], tuple(
            s.station_id for s in track_database(net, d).stations)) for d in net.routes)
    except ValueError as exc:
        raise StudyError(str(path), "network.folder", str(exc)) from None


def _check_types_used(path: Path, study: Study, vehicles: Sequence[RouteVehicle],
                      route_path: Path) -> None:
    """Every vType ``route_file_types`` maps is one the file's vehicles use (else a typo)."""
    used = {v.type_id for v in vehicles}
    for vtype in study.timetable.route_file_types:
        if vtype not in used:
            raise StudyError(str(path), f"timetable.route_file_types.{vtype}",
                             f"no vehicle of {route_path.name} has this vType (they have "
                             f"{', '.join(sorted(used))})")


def _departure(route_path: Path, study: Study, vehicle: RouteVehicle,
               directions: Sequence[LineDirection]) -> DepartureConfig:
    """One vehicle as a departure of the study (StudyError naming the vehicle)."""
    where = vehicle.element
    direction = _direction_of(route_path, vehicle, directions, study.timetable.directions)
    train = _train_of(route_path, study, vehicle)
    stops = vehicle.stops
    if not study.timetable.stop_at_stations:
        if stops:
            raise StudyError(str(route_path), f"{where} stop[0]", "the study's trains run "
                             "through (stop_at_stations = false): give no stops")
        return DepartureConfig(time_s=vehicle.depart_s, direction=direction.name, train=train,
                               name=vehicle.vehicle_id)
    _check_stops(route_path, where, [s.stop_id for s in stops], direction)
    first = stops[0]
    time_s = max(vehicle.depart_s + (first.duration_s or 0.0),
                 first.until_s if first.until_s is not None else 0.0)
    return DepartureConfig(time_s=time_s, direction=direction.name, train=train,
                           name=vehicle.vehicle_id, stops=tuple(_stop_time(s) for s in stops[1:]))


def _stop_time(stop: RouteStop) -> StopTimeConfig:
    return StopTimeConfig(stop=stop.stop_id, arrival_s=stop.arrival_s, until_s=stop.until_s,
                          dwell_s=stop.duration_s)


def _direction_of(route_path: Path, vehicle: RouteVehicle, directions: Sequence[LineDirection],
                  run: Sequence[str]) -> LineDirection:
    """The direction whose route is the vehicle's, else the one containing it."""
    equal = [d for d in directions if d.edges == vehicle.edges]
    found = equal or [d for d in directions if _contains(d.edges, vehicle.edges)]
    where = f"{vehicle.element} route"
    if not found:
        raise StudyError(str(route_path), where, f"its edges {_shown(vehicle.edges)} are no "
                         "direction's route nor a run of one: the line's routes are "
                         + "; ".join(f"{d.name}: {_shown(d.edges)}" for d in directions))
    if len(found) > 1:
        raise StudyError(str(route_path), where, f"its edges {_shown(vehicle.edges)} fit "
                         f"directions {', '.join(d.name for d in found)}: ambiguous")
    if found[0].name not in run:
        raise StudyError(str(route_path), where, f"it runs direction {found[0].name!r}, which "
                         f"is not one of timetable.directions {list(run)}")
    return found[0]


def _contains(route: tuple[str, ...], run: tuple[str, ...]) -> bool:
    n = len(run)
    return any(route[k:k + n] == run for k in range(len(route) - n + 1))


def _shown(edges: Sequence[str]) -> str:
    """A route for a message: its first and last edges when it is long."""
    if len(edges) <= 6:
        return " ".join(edges)
    return f"{' '.join(edges[:3])} ... {' '.join(edges[-2:])} ({len(edges)} edges)"


def _train_of(route_path: Path, study: Study, vehicle: RouteVehicle) -> str:
    mapping: Mapping[str, str] = study.timetable.route_file_types
    if vehicle.type_id in mapping:
        return mapping[vehicle.type_id]
    if study.is_train_name(vehicle.type_id):
        return vehicle.type_id
    raise StudyError(str(route_path), f"{vehicle.element} type", f"vType {vehicle.type_id!r} "
                     "is no train of the study: map it in [timetable] route_file_types "
                     f"(e.g. {{ {vehicle.type_id} = \"rolling_stock\" }}) or name a vType "
                     "after a train ('rolling_stock', a [stocks] key, a library train)")


def _check_stops(route_path: Path, where: str, stop_ids: Sequence[str],
                 direction: LineDirection) -> None:
    """A stop at every stop of the direction, in its order, and at no other place."""
    problem = stop_order_problem(stop_ids, direction)
    if problem is None and list(stop_ids) != list(direction.stops):
        missing = [s for s in direction.stops if s not in stop_ids]
        problem = (f"has no <stop> at {', '.join(missing)}: the study's trains stop at every "
                   f"stop of direction {direction.name} ({', '.join(direction.stops)})")
    if problem is not None:
        raise StudyError(str(route_path), f"{where} stop", problem)


def stop_order_problem(stop_ids: Sequence[str], direction: LineDirection) -> str | None:
    """Why these stops are not stops of the direction in its running order (None: they are).

    >>> up = LineDirection("up", ("a", "b"), ("s1", "s2", "s3"))
    >>> stop_order_problem(["s1", "s3"], up) is None
    True
    >>> stop_order_problem(["s3", "s2"], up)
    'stop s2 comes before s3 on direction up (s1, s2, s3)'
    """
    order = {s: k for k, s in enumerate(direction.stops)}
    listed = f"{direction.name} ({', '.join(direction.stops)})"
    for k, stop in enumerate(stop_ids):
        if stop not in order:
            return f"{stop} is not a stop of direction {listed}"
        if k and order[stop] <= order[stop_ids[k - 1]]:
            return f"stop {stop} comes before {stop_ids[k - 1]} on direction {listed}"
    return None
