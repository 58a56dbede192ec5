"""What the train-control loop (traci_control.controller) is built from and handed: its rules,
the train types of the mix, and a train being put on the track."""

from __future__ import annotations

import math
from dataclasses import dataclass

from capacity.model.stock import RollingStock
from capacity.run.spec import StopTime
from traci_control.route_authority import Order

__all__ = ["ControlRules", "Entering", "TrainTypes"]


@dataclass(frozen=True, slots=True)
class ControlRules:
    dt_s: float
    dwell_s: float
    stopping: bool
    speed_tolerance_mps: float
    # (timetable direction, priority): higher first in the interlocking's order (others 0)
    priorities: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True, slots=True)
class Entering:
    """A train being put on the track at its first stop (SUMO inserts it during the step)."""

    vehicle_id: str
    direction: str
    scheduled_depart_s: float
    length_m: float
    train_type: int = 0
    front_m: float | None = None  # where its front stands (None: at its route's first stop)
    # a train turning back: its place in the order (the inbound's) and its route out
    precedence: Order | None = None
    hold_to_m: float = -math.inf
    boards_ahead: bool = False  # it stands before its first stop (a tail track's train)
    stop_times: tuple[StopTime, ...] = ()  # a given train's schedule at its later stops


@dataclass(frozen=True, slots=True)
class TrainTypes:
    """Per train type of the mix: service rate (the driver's curves), emergency rate (the
    brakes' capability) and the stock whose traction caps its commands (``RollingStock.
    accel_mps2``; empty: none, SUMO's vType accel alone, as for PTC freight, whose own
    physics set its speed)."""

    service_mps2: tuple[float, ...]
    brakes_mps2: tuple[float, ...]
    traction: tuple[RollingStock, ...] = ()
