"""A train under control: its live record (the one stateful layer besides SUMO).

The controller (traci_control.controller) updates it every step; a finished train's record
becomes its passages and run time (traci_control.train_records).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from capacity.run.records import Approach
from traci_control.trains import Event, TrainState


@dataclass(slots=True)
class ControlledTrain:
    vehicle_id: str
    direction: str
    scheduled_depart_s: float
    depart_pos_m: float
    length_m: float
    state: TrainState
    front_m: float = math.nan
    speed_mps: float = 0.0
    ma_m: float = math.inf
    permitted_mps: float = math.inf
    decel_cap_mps2: float = math.inf
    train_type: int = 0  # index into the controller's mix
    events: list[Event] = field(default_factory=list)
    approach: list[float] | None = None  # [start_s, end_s, min_margin_m, speed_at_min_mps]
    approaches: list[Approach] = field(default_factory=list)
    left_s: float = math.nan  # when it left the network at the end of its route
    service: str = ""  # the timetable direction it runs as ("": its route, ``direction``)
    # its place in the interlocking's first come, first served order (None: its scheduled
    # departure and id) and how far it holds its route at least (a turnback's route out)
    precedence: tuple[float, float, str] | None = None
    hold_to_m: float = -math.inf
    retimed: bool = False  # its scheduled departure becomes its departure from its first stop
    # a given train's own dwell and earliest departure per stop (None / (): the line's dwells)
    dwells_s: tuple[float, ...] | None = None
    not_before_s: tuple[float, ...] = ()


def record_margin(train: ControlledTrain, binding: bool, margin_m: float, speed_mps: float,
                  time_s: float) -> None:
    """Open or extend the train's current MA approach (its least margin), or close it."""
    if not binding:
        close_approach(train)
        return
    if train.approach is None:
        train.approach = [time_s, time_s, margin_m, speed_mps]
    train.approach[1] = time_s
    if margin_m < train.approach[2]:
        train.approach[2:] = [margin_m, speed_mps]


def close_approach(train: ControlledTrain) -> None:
    if train.approach is not None:
        start_s, end_s, margin_m, speed_mps = train.approach
        train.approaches.append(
            Approach(train.vehicle_id, train.service or train.direction, start_s, end_s,
                     margin_m, speed_mps)
        )
        train.approach = None
