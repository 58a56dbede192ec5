"""The train-control loop: every step, for every train, MA -> permitted speed -> command.

The controller owns the live per-train records (the one stateful layer besides SUMO).
Each step it
  1. checks the safety invariants of the step just simulated against what it granted:
     no front beyond the MA, no speed above the permitted speed + tolerance;
  2. asks the signalling scheme for every train's MA (per direction);
  3. advances each train's operating state machine (traci_control.trains);
  4. combines civil speed limit, station stop and MA into the permitted speed and commands
     it with ``setSpeed`` (SUMO's own safe-speed check is off).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from capacity.errors import SafetyViolation
from capacity.onboard import AuthorityModel, ServiceBrakingModel, line_speed_mps
from capacity.records import Passage, RunTime
from capacity.track import TrackDatabase
from traci_control import sumo_api
from traci_control.schemes import SignallingScheme
from traci_control.trains import (
    Event,
    EventKind,
    Phase,
    TrainState,
    advance,
    initial_state,
    stop_target_m,
)

MA_TOLERANCE_M = 1e-6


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
    events: list[Event] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class ControlRules:
    service_decel_mps2: float
    dt_s: float
    dwell_s: float
    stopping: bool
    speed_tolerance_mps: float


class Controller:
    def __init__(
        self,
        tracks: Mapping[str, TrackDatabase],
        scheme: Mapping[str, SignallingScheme],
        authority: AuthorityModel,
        rules: ControlRules,
    ) -> None:
        self._tracks = tracks
        self._scheme = scheme
        self._authority = authority
        self._rules = rules
        self._station = ServiceBrakingModel(rules.service_decel_mps2, rules.dt_s)
        self._stops = {d: tuple(s.stop_pos_m for s in t.stations) for d, t in tracks.items()}
        self._trains: dict[str, ControlledTrain] = {}
        self.finished: list[ControlledTrain] = []

    def admit(
        self,
        vehicle_id: str,
        direction: str,
        scheduled_depart_s: float,
        depart_pos_m: float,
        length_m: float,
    ) -> None:
        """Take a train SUMO has just inserted (front at ``depart_pos_m``) under control."""
        self._trains[vehicle_id] = ControlledTrain(
            vehicle_id,
            direction,
            scheduled_depart_s,
            depart_pos_m,
            length_m,
            initial_state(scheduled_depart_s),
        )

    def retire(self, vehicle_id: str) -> None:
        self.finished.append(self._trains.pop(vehicle_id))

    @property
    def active(self) -> int:
        return len(self._trains)

    def train(self, vehicle_id: str) -> ControlledTrain:
        """The live record of a train in the network (KeyError once it has left)."""
        return self._trains[vehicle_id]

    def step(self, time_s: float) -> None:
        observed = sumo_api.observe()
        for direction in self._tracks:
            trains = [t for t in self._trains.values() if t.direction == direction]
            if trains:
                self._control_direction(direction, trains, observed, time_s)

    def _control_direction(
        self,
        direction: str,
        trains: list[ControlledTrain],
        observed: Mapping[str, tuple[float, float]],
        time_s: float,
    ) -> None:
        speeds = np.array([observed[t.vehicle_id][0] for t in trains])
        fronts = np.array([t.depart_pos_m + observed[t.vehicle_id][1] for t in trains])
        lengths = np.array([t.length_m for t in trains])
        order = np.argsort(-fronts, kind="stable")
        fronts, speeds = fronts[order], speeds[order]
        tails = fronts - lengths[order]
        ma = self._scheme[direction].authorities_m(fronts, tails)
        for k, idx in enumerate(order):
            train = trains[idx]
            self._check(train, float(fronts[k]), float(speeds[k]), time_s)
            self._drive(
                train, float(fronts[k]), float(tails[k]), float(speeds[k]), float(ma[k]), time_s
            )

    def _check(
        self, train: ControlledTrain, front_m: float, speed_mps: float, time_s: float
    ) -> None:
        if front_m > train.ma_m + MA_TOLERANCE_M:
            raise SafetyViolation(
                f"t={time_s:.1f} s: {train.vehicle_id} front {front_m:.2f} m "
                f"is beyond its movement authority {train.ma_m:.2f} m"
            )
        if speed_mps > train.permitted_mps + self._rules.speed_tolerance_mps:
            raise SafetyViolation(
                f"t={time_s:.1f} s: {train.vehicle_id} at {speed_mps:.3f} m/s "
                f"exceeds its permitted speed {train.permitted_mps:.3f} m/s"
            )

    def _drive(
        self,
        train: ControlledTrain,
        front_m: float,
        tail_m: float,
        speed_mps: float,
        ma_m: float,
        time_s: float,
    ) -> None:
        rules, stops = self._rules, self._stops[train.direction]
        train.front_m, train.speed_mps = front_m, speed_mps
        train.state, events = advance(
            train.state,
            front_m,
            speed_mps,
            time_s,
            rules.dt_s,
            stops,
            rules.stopping,
            rules.dwell_s,
        )
        train.events.extend(events)
        permitted = self._permitted_mps(train, front_m, tail_m, ma_m)
        train.ma_m, train.permitted_mps = ma_m, permitted
        sumo_api.set_speed(train.vehicle_id, permitted)

    def _permitted_mps(
        self, train: ControlledTrain, front_m: float, tail_m: float, ma_m: float
    ) -> float:
        if train.state.phase is Phase.DWELLING:
            return 0.0
        rules = self._rules
        track = self._tracks[train.direction]
        speed = line_speed_mps(track, front_m, tail_m, rules.service_decel_mps2, rules.dt_s)
        if ma_m < math.inf:
            speed = min(speed, self._authority.permitted_speed_mps(ma_m - front_m))
        stop_m = stop_target_m(train.state, self._stops[train.direction], rules.stopping)
        if stop_m is not None:
            speed = min(speed, self._station.permitted_speed_mps(stop_m - front_m))
        return speed


def passages_of(train: ControlledTrain, track: TrackDatabase) -> list[Passage]:
    """One passage row per station the train reached."""
    rows: dict[int, dict[str, float]] = {}
    for event in train.events:
        rows.setdefault(event.station_index, {})[f"{event.kind.value}_s"] = event.time_s
    return [
        Passage(train.vehicle_id, train.direction, track.stations[i].name, i, **times)
        for i, times in sorted(rows.items())
    ]


def run_time_of(train: ControlledTrain, n_stations: int) -> RunTime | None:
    """Scheduled departure from the first station to arrival at / passing the last one."""
    last = n_stations - 1
    for event in train.events:
        if event.station_index == last and event.kind in (EventKind.ARRIVE, EventKind.THROUGH):
            return RunTime(
                train.vehicle_id, train.direction, train.scheduled_depart_s, event.time_s
            )
    return None
