"""Per-train operating state: a pure state machine advanced once per simulation step.

A train is inserted standing at its first station at its scheduled departure time, runs
to each station, stops there (service-braking to the platform end) and dwells, or passes
through when the timetable has no stops, and finally runs off the exit track.

A stop counts as made when the train stands still with its front less than
``STOP_TOLERANCE_M`` before the stopping point, or anywhere beyond it (an overrun is not
re-approached; the braking curves never produce one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

from capacity.run.spec import StopTime

STANDSTILL_MPS = 0.01  # below this a train counts as stopped
STOP_TOLERANCE_M = 0.5  # a stop counts as made within this distance of the stopping point


class Phase(Enum):
    DWELLING = "standing at a station"
    RUNNING = "running to the next station"
    CLEARING = "past the last station, running off the exit track"


class EventKind(Enum):
    ARRIVE = "arrive"
    DEPART = "depart"
    THROUGH = "through"


@dataclass(frozen=True, slots=True)
class Event:
    kind: EventKind
    station_index: int
    time_s: float


@dataclass(frozen=True, slots=True)
class TrainState:
    """``station_index``: where the train stands (DWELLING) or the next station (RUNNING)."""

    phase: Phase
    station_index: int
    dwell_until_s: float
    moving: bool = False


def running_to_first_stop() -> TrainState:
    """Running to its first station to stop there (a train that starts before it, in a tail
    track); it counts as moving already, so it leaves no departure before that station."""
    return TrainState(Phase.RUNNING, 0, 0.0, moving=True)


def initial_state(scheduled_depart_s: float) -> TrainState:
    """Standing at the first station, free to leave at the scheduled departure."""
    return TrainState(Phase.DWELLING, 0, scheduled_depart_s)


def advance(
    state: TrainState,
    front_m: float,
    speed_mps: float,
    time_s: float,
    dt_s: float,
    stops_m: tuple[float, ...],
    stopping: bool,
    dwell_s: float | tuple[float, ...],
    turns_back: bool = False,
    not_before_s: tuple[float, ...] = (),
) -> tuple[TrainState, tuple[Event, ...]]:
    """One step of the state machine from the observed front position and speed.

    ``dwell_s`` is one dwell for every stop, or one per stop (the line's own station dwells).
    ``turns_back``: the route ends at a terminal, where the train stays standing after its last
    stop (it leaves as another service: traci_control.simulation).  ``not_before_s``: per stop,
    the earliest a given train leaves it (its scheduled departure; -inf: none), as SUMO's
    ``until``: it stands for its dwell and until then.
    """
    if state.phase is Phase.DWELLING:
        if time_s + 1e-9 < state.dwell_until_s:
            return state, ()
        return _leave(state, len(stops_m)), ()
    events: tuple[Event, ...] = ()
    if not state.moving and speed_mps > STANDSTILL_MPS:
        state = replace(state, moving=True)
        events = (Event(EventKind.DEPART, state.station_index - 1, time_s - dt_s),)
    if state.phase is Phase.CLEARING:
        return state, events
    target_m = stops_m[state.station_index]
    if stopping:
        if target_m - front_m < STOP_TOLERANCE_M and speed_mps < STANDSTILL_MPS:
            arrival = Event(EventKind.ARRIVE, state.station_index, time_s)
            dwell = dwell_s if isinstance(dwell_s, float | int) else dwell_s[state.station_index]
            if turns_back and state.station_index == len(stops_m) - 1:
                dwell = math.inf
            leave_s = time_s + dwell
            if not_before_s:
                leave_s = max(leave_s, not_before_s[state.station_index])
            dwelling = TrainState(Phase.DWELLING, state.station_index, leave_s)
            return dwelling, (*events, arrival)
    elif front_m >= target_m:
        through = Event(EventKind.THROUGH, state.station_index, time_s)
        return _leave(replace(state, moving=True), len(stops_m)), (*events, through)
    return state, events


def _leave(state: TrainState, n_stations: int) -> TrainState:
    nxt = state.station_index + 1
    phase = Phase.RUNNING if nxt < n_stations else Phase.CLEARING
    return TrainState(phase, nxt, state.dwell_until_s, moving=state.moving)


def stop_target_m(state: TrainState, stops_m: tuple[float, ...], stopping: bool) -> float | None:
    """Where the train must be standing next (None: no station stop ahead)."""
    if state.phase is Phase.RUNNING and stopping:
        return stops_m[state.station_index]
    return None


def scheduled_stops(
    station_ids: tuple[str, ...],
    dwells_s: tuple[float, ...],
    stop_times: Sequence[StopTime],
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A given train's dwell and earliest departure at each stop of its route: the line's
    ``dwells_s`` (one per stop) where its schedule (``stop_times``, by station id) gives no
    dwell, -inf where it gives no departure.

    >>> scheduled_stops(("a", "b", "c"), (0.0, 30.0, 30.0), [StopTime("b", 20.0, 125.0)])
    ((0.0, 20.0, 30.0), (-inf, 125.0, -inf))
    """
    index = {s: k for k, s in enumerate(station_ids)}
    dwells, until = list(dwells_s), [-math.inf] * len(dwells_s)
    for st in stop_times:
        if st.stop not in index:
            raise ValueError(f"{st.stop} is not a stop of the route ({', '.join(station_ids)})")
        k = index[st.stop]
        dwells[k] = dwells[k] if st.dwell_s is None else st.dwell_s
        until[k] = until[k] if st.until_s is None else st.until_s
    return tuple(dwells), tuple(until)
