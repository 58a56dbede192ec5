"""Each given train's delay at its stops: the ``train_delays`` table and the timetable's verdict.

A given timetable (``[[timetable.departures]]``, or a SUMO route file read into them,
capacity.study.route_timetable) is run once per scheme (capacity.run.engine).  For each of its
trains this compares, at the stops of its direction, when it was due and when it was there
(the run's station passages, capacity.run.records):

- its departure from its first stop, due at ``time_s``;
- at a later stop, its arrival, where its schedule gives ``arrival_s``, and its departure,
  where it gives ``until_s`` (``scheduled_by`` = ``given``);
- at its last stop, without an ``arrival_s`` there, its arrival as a lone train of its type
  would make it (``scheduled_by`` = ``lone run``): from its last scheduled departure (from the
  first stop or a later stop's ``until_s``), the unimpeded run's time from that stop on, plus
  what its own dwells (``dwell_s``) add to the lone train's at the stops between -- for a
  timetable without schedules, its departure time plus the lone train's run time, as before.

``delay_s`` = actual - scheduled (negative: early); a train that never got there has no actual
time (NaN).  The verdict (``timetable_probe``) is the one of a headway run: a train is late
when its delay at its last stop exceeds ``[sweep] tolerance`` of its scheduled run time (first
departure to last arrival), and the worst such excess is the "worst delay x %".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import pandas as pd

from capacity.analysis.headway import Probe
from capacity.run.plans import timetable_of
from capacity.run.records import Passage, RunRecords
from capacity.study.schema import StopTimeConfig, Study

#: The columns of one run's delay frame, in order.
DELAY_COLUMNS: Final = ("train", "direction", "stock", "stop", "stop_index", "event",
                        "scheduled_s", "actual_s", "delay_s", "scheduled_by")
#: Rows sorted by scheduled time, then train and stop (arrival before departure).
SORT_KEY: Final = ("scheduled_s", "train", "stop_index", "event")

#: A lone train's times at each station of its route after its scheduled departure:
#: station index -> (arrival s, departure s).
Offsets = Mapping[int, tuple[float, float]]


@dataclass(frozen=True, slots=True)
class _Given:
    """One given train: its id, direction, stock name, departure and schedule by stop id."""

    train: str
    direction: str
    stock: str
    time_s: float
    stops: Mapping[str, StopTimeConfig]


def delay_frame(study: Study, records: RunRecords, lone: Sequence[RunRecords]) -> pd.DataFrame:
    """Every given train's delays in one timetable run (DELAY_COLUMNS, sorted by SORT_KEY);
    ``lone`` are the scheme's unimpeded runs, the references of ``lone run`` rows."""
    references = _references(lone)
    at = {(p.train, p.station_index): p for p in records.passages}
    rows: list[dict[str, object]] = []
    for g in _given(study):
        stations = _station_ids(records, g.direction)
        ref = references.get((g.direction, g.stock), {})
        for k, event, scheduled_s, by in _schedule_rows(g, stations, ref):
            passage = at.get((g.train, k))
            actual_s = math.nan if passage is None else _actual_s(passage, event)
            rows.append({"train": g.train, "direction": g.direction, "stock": g.stock,
                         "stop": stations[k], "stop_index": k, "event": event,
                         "scheduled_s": scheduled_s, "actual_s": actual_s,
                         "delay_s": actual_s - scheduled_s, "scheduled_by": by})
    frame = pd.DataFrame(rows, columns=list(DELAY_COLUMNS))
    return frame.sort_values(list(SORT_KEY), kind="stable", ignore_index=True)


def timetable_probe(delays: pd.DataFrame, tolerance: float) -> Probe:
    """The timetable's verdict: each train's delay at its last stop as a fraction of its
    scheduled run time; late (not passed) above ``tolerance``, or if a train never arrived."""
    worst, longest_s = -math.inf, 0.0
    for _, rows in delays.groupby("train", sort=False):
        start = rows[(rows["stop_index"] == 0) & (rows["event"] == "departure")]
        end = rows[rows["event"] == "arrival"].sort_values("stop_index").tail(1)
        if start.empty or end.empty:
            continue
        start_s, due_s = float(start["scheduled_s"].iloc[0]), float(end["scheduled_s"].iloc[0])
        actual_s = float(end["actual_s"].iloc[0])
        excess = (actual_s - due_s) / (due_s - start_s) if math.isfinite(actual_s) else math.inf
        worst, longest_s = max(worst, excess), max(longest_s, actual_s - start_s)
    if worst == -math.inf:  # no train with a departure and an arrival: nothing ran
        worst = math.inf
    return Probe(math.nan, longest_s, worst, bool(worst <= tolerance))


def most_delayed(delays: pd.DataFrame) -> str:
    """The largest delay in words: ``up.2 +95 s at up_st03`` ("" without delays)."""
    known = delays.dropna(subset=["delay_s"])
    if known.empty:
        return ""
    row = known.loc[known["delay_s"].idxmax()]
    return f"{row['train']} {row['delay_s']:+.0f} s at {row['stop']} ({row['event']})"


def _given(study: Study) -> list[_Given]:
    """The study's given trains with their vehicle ids and stock names."""
    timetable = timetable_of(study)
    stocks = study.train_types()
    return [_Given(vid, d.direction, stocks[train_type].name, d.time_s,
                   {s.stop: s for s in d.stops})
            for vid, d, (_, _, train_type) in zip(timetable.given_ids(),
                                                  study.timetable.departures,
                                                  timetable.departures, strict=True)]


def _station_ids(records: RunRecords, direction: str) -> tuple[str, ...]:
    """The stop ids of a direction's route, as the run simulated it."""
    track = records.tracks.get(direction)
    return tuple(s.station_id for s in track.stations) if track is not None else ()


def _schedule_rows(g: _Given, stations: Sequence[str], ref: Offsets
                   ) -> list[tuple[int, str, float, str]]:
    """One train's scheduled times (the module docstring): (stop index, event, scheduled s,
    scheduled by)."""
    def row(k: int, event: str, scheduled_s: float, by: str) -> tuple[int, str, float, str]:
        return k, event, scheduled_s, by
    if not stations:
        return []
    rows = [row(0, "departure", g.time_s, "given")]
    anchor_k, anchor_s, extra_s = 0, g.time_s, 0.0
    last = len(stations) - 1
    for k in range(1, len(stations)):
        st = g.stops.get(stations[k])
        if st is not None and st.arrival_s is not None:
            rows.append(row(k, "arrival", st.arrival_s, "given"))
        elif k == last and k in ref and (anchor_k == 0 or anchor_k in ref):
            left_s = 0.0 if anchor_k == 0 else ref[anchor_k][1]  # the lone train's departure
            rows.append(row(k, "arrival", anchor_s + ref[k][0] - left_s + extra_s, "lone run"))
        if st is not None and st.until_s is not None:
            rows.append(row(k, "departure", st.until_s, "given"))
            anchor_k, anchor_s, extra_s = k, st.until_s, 0.0
        elif st is not None and st.dwell_s is not None and k in ref:
            extra_s += st.dwell_s - (ref[k][1] - ref[k][0])
    return rows


def _actual_s(passage: Passage, event: str) -> float:
    """When the train arrived at (or passed) a station, or left it."""
    if event == "departure":
        return passage.depart_s
    return passage.arrive_s if math.isfinite(passage.arrive_s) else passage.through_s


def _references(lone: Sequence[RunRecords]) -> Mapping[tuple[str, str], Offsets]:
    """The lone trains' station times after their scheduled departure, by (direction, stock)."""
    refs: dict[tuple[str, str], dict[int, tuple[float, float]]] = {}
    for records in lone:
        for rt in records.run_times:
            times = refs.setdefault((rt.direction, rt.stock), {})
            for p in records.passages:
                if p.train == rt.train and p.direction == rt.direction:
                    arrive_s = p.arrive_s if math.isfinite(p.arrive_s) else p.through_s
                    depart_s = p.depart_s if math.isfinite(p.depart_s) else p.through_s
                    times[p.station_index] = (arrive_s - rt.scheduled_depart_s,
                                              depart_s - rt.scheduled_depart_s)
    return refs
