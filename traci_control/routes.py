"""SUMO route files: the train vType, one route per direction, optional timetabled trips.

The vType uses SUMO's Krauss model with ``sigma=0`` and ``speedDev=0`` (deterministic):
under the controller only its ``accel`` and ``decel`` caps act, because the safe-speed check
is switched off (sumo_api.CONTROLLER_ONLY_SPEED_MODE).  ``accel`` is the train's maximum
acceleration; the controller's commands follow its tractive-effort curve below it
(traci_control.traction_limit).  SUMO's Rail model is not used: it takes the grade at the
front only, adds resistance and grade to its braking cap and ignores ``setDecel`` and
``accel`` (docs/models/traction.md, "Why not SUMO's Rail model").
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from capacity.model.stock import RollingStock

TRAIN_TYPE_ID = "train"


@dataclass(frozen=True, slots=True)
class PlannedTrip:
    """A trip SUMO runs on its own (plain-SUMO benchmark): departure and station stops."""

    vehicle_id: str
    route_id: str
    depart_s: float
    depart_pos_m: float
    stops: tuple[str, ...]
    dwell_s: float


def vtype_xml(
    stock: RollingStock, max_speed_mps: float, type_id: str = TRAIN_TYPE_ID, vclass: str = "rail"
) -> str:
    """The vType of one train type; ``vclass`` must be one every route lane allows (SUMO will
    not insert a train on a lane that does not: networks.build.BuiltNetwork.vclass)."""
    attrs = {
        "id": type_id,
        "vClass": vclass,
        "length": f"{stock.length_m:.3f}",
        "accel": f"{stock.max_accel_mps2:.4f}",
        "decel": f"{stock.emergency_decel_mps2:.4f}",
        "emergencyDecel": f"{stock.emergency_decel_mps2 + 0.3:.4f}",
        "sigma": "0",
        "speedFactor": "1",
        "speedDev": "0",
        "minGap": "0",
        "maxSpeed": f"{max_speed_mps:.3f}",
        "carFollowModel": "Krauss",
    }
    return "    <vType " + " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items()) + "/>\n"


def trip_xml(trip: PlannedTrip) -> str:
    stops = "".join(
        f'        <stop trainStop={quoteattr(s)} duration="{trip.dwell_s:.1f}"/>\n'
        for s in trip.stops
    )
    return (
        f'    <vehicle id={quoteattr(trip.vehicle_id)} type="{TRAIN_TYPE_ID}" '
        f'route={quoteattr(trip.route_id)} depart="{trip.depart_s:.2f}" '
        f'departPos="{trip.depart_pos_m:.3f}" departSpeed="0">\n{stops}    </vehicle>\n'
    )


def type_id_of(index: int) -> str:
    """The vType id of the mix's ``index``-th train type (the first keeps TRAIN_TYPE_ID)."""
    return TRAIN_TYPE_ID if index == 0 else f"{TRAIN_TYPE_ID}{index}"


def write_route_file(
    path: Path,
    stock: RollingStock | Sequence[RollingStock],
    max_speed_mps: float,
    routes: Mapping[str, Sequence[str]],
    trips: Iterable[PlannedTrip] = (),
    vclass: str = "rail",
) -> Path:
    """Write the vTypes (one per train type, ids from ``type_id_of``, of SUMO vehicle class
    ``vclass``), routes (id = direction) and trips sorted by departure (notes: unsorted route
    files drop flows)."""
    stocks = [stock] if isinstance(stock, RollingStock) else list(stock)
    body = [vtype_xml(s, max_speed_mps, type_id_of(k), vclass) for k, s in enumerate(stocks)]
    body += [
        f"    <route id={quoteattr(rid)} edges={quoteattr(' '.join(edges))}/>\n"
        for rid, edges in routes.items()
    ]
    body += [trip_xml(t) for t in sorted(trips, key=lambda t: (t.depart_s, t.vehicle_id))]
    path.write_text("<routes>\n" + "".join(body) + "</routes>\n", encoding="utf-8")
    return path
