"""Turnbacks at a terminal with real libsumo (networks.terminal, networks.tail_track).

A 4 km line, stations at 0, 2000 and 4000 m, the last a scissors stub terminal or a through
station with a tail track beyond; 60 m LRVs, a 60 s layover.  At the scissors, up trains take
platforms 1 and 2 in turn and leave again as down trains from the same platform; the one
leaving platform 1 and the one arriving at platform 2 both cross the scissors' diamond.  With
the tail track, every train alights at the up platform, turns back in the tail and boards at
the down platform.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Final

import pytest

from capacity.model.track import TrackDatabase
from capacity.model.track_graph import TrackGraph
from capacity.run.plans import run_spec
from capacity.run.spec import RunSpec, built_network
from capacity.run.sweep import plans_of
from capacity.study.load import load_study
from capacity.study.schema import Study
from networks.track_graph import track_graph
from traci_control.simulation import Simulation, sumo_session
from traci_control.simulation import run as simulate

pytestmark = pytest.mark.integration

STUDIES: Final = Path(__file__).resolve().parents[1] / "studies"
LAYOVER_S: Final = 60.0
TRAINS: Final = 4
INTO_P2: Final = ("term_up_x1", "term_up_x2")  # the diagonals, each into the diamond and out
OUT_OF_P1: Final = ("term_down_x1", "term_down_x2")


def _spec(kind: str, headway_s: float, terminal: str = "scissors") -> RunSpec:
    study = Study.model_validate({
        "network": {"n_stations": 3, "station_spacing_m": 2000.0, "terminal": terminal},
        "rolling_stock": {"name": "lrv", "length_m": 60.0},
        "timetable": {"trains_per_direction": TRAINS, "dwell_s": 20.0,
                      "layover_s": LAYOVER_S, "directions": ["up", "down"]},
        "schemes": [{"type": kind}],
    })
    return run_spec(study, plans_of(study)[0], headway_s)


class _Run:
    """A run stepped by hand: after each step, which trains' bodies are on which sections."""

    def __init__(self, sim: Simulation, graph: TrackGraph,
                 tracks: Mapping[str, TrackDatabase]) -> None:
        self.sim, self.graph, self.tracks = sim, graph, tracks

    def on(self) -> dict[str, set[str]]:
        found: dict[str, set[str]] = {}
        for t in self.sim.controller.live_trains():
            for p in self.graph.route(self.tracks[t.direction].edges):
                if p.end_m > t.front_m - t.length_m and p.start_m < t.front_m:
                    found.setdefault(p.section, set()).add(t.vehicle_id)
        return found


def _steps(spec: RunSpec) -> Iterator[tuple[_Run, float]]:
    net = built_network(spec)
    graph = track_graph(net.net_file, net.additional_file)
    with sumo_session(spec, net) as tracks:
        sim = Simulation(spec, tracks, graph=graph, net=net)
        while not sim.done:
            time_s = sim.step()
            yield _Run(sim, graph, tracks), time_s


@pytest.mark.parametrize("kind", ["fixed-block", "moving-block-worst-case"])
def test_turnbacks_never_share_a_platform_or_the_diamond(kind: str) -> None:
    """Every up train turns back as the down train of its number, after at least the
    layover; at no step are two trains on one section of a platform track, or trains on
    both diagonals of the scissors at once."""
    spec = _spec(kind, 90.0)
    routes = built_network(spec).routes
    shared = 0
    for run, _ in _steps(spec):
        stubs = {run.graph.section_of(e).id for e in (*routes["up"][-2:], *routes["down"][:2])}
        on = run.on()
        shared += sum(len(on.get(s, set())) > 1 for s in stubs)
        shared += bool(set().union(*(on.get(e, set()) for e in INTO_P2))
                       and set().union(*(on.get(e, set()) for e in OUT_OF_P1)))
    turns = run.sim.turns
    assert shared == 0
    assert [(t.inbound, t.outbound) for t in turns] == [
        (f"up_{k:03d}", f"down_{k:03d}") for k in range(TRAINS)]
    assert all(t.depart_s - t.arrive_s >= LAYOVER_S for t in turns)


def test_a_departure_from_platform_1_waits_for_an_arrival_crossing_to_platform_2() -> None:
    """Fixed block, a train every 90 s: when up_000 (platform 1) is due out, up_001 is
    crossing the scissors towards platform 2 (due at the home signal before down_000 has drawn
    up the 190 m to its starter: it called its route first, RouteAuthority.call_ahead_s);
    down_000 waits at its starter until the diamond is clear (measured: 18 s), so its layover
    is longer than the least one; up_001 leaves platform 2 straight, on time."""
    waited_for_crossing = 0
    for run, time_s in _steps(_spec("fixed-block", 90.0)):
        ready = [t for t, arrive_s in run.sim.controller.at_terminal()
                 if t.direction == "up" and time_s >= arrive_s + LAYOVER_S + 1.0]
        crossing = set().union(*(run.on().get(e, set()) for e in INTO_P2))
        waited_for_crossing += bool(ready and crossing)
    layovers = {t.inbound: t.depart_s - t.arrive_s for t in run.sim.turns}
    assert waited_for_crossing > 0
    assert layovers["up_000"] > LAYOVER_S + 10.0 and layovers["up_001"] == LAYOVER_S


def test_a_tail_track_turns_one_train_at_a_time_and_caps_the_headway() -> None:
    """Fixed block, a train every 90 s: each up train alights, turns back in the tail track
    and boards at the down platform as the down train of its number (its run time counted
    from leaving that platform); one train at a time stands in the tail, so the next waits at
    the end of its platform (held on ``up_exit``, the track into the tail)."""
    spec = _spec("fixed-block", 90.0, "tail_track")
    net = built_network(spec)
    in_tail = 0
    for run, _ in _steps(spec):
        tail = run.graph.section_of(net.routes["up"][-1]).id
        in_tail = max(in_tail, len(run.on().get(tail, set())))
    records = simulate(spec)
    assert in_tail == 1 and records.failure == ""
    assert [(t.inbound, t.outbound) for t in run.sim.turns] == [
        (f"up_{k:03d}", f"down_{k:03d}") for k in range(TRAINS)]
    boarding = [p for p in records.passages if p.direction == "down" and p.station_index == 0]
    assert len(boarding) == TRAINS
    assert all(p.depart_s - p.arrive_s >= 20.0 for p in boarding)  # the station dwell
    starts = {r.train: r.scheduled_depart_s for r in records.run_times if r.direction == "down"}
    assert starts == {p.train: p.depart_s for p in boarding}
    assert records.held_s.get("up_exit", 0.0) > 0.0


EVERY_SCHEME: Final = f"""
[network]
n_stations = 4
station_spacing_m = 2000.0
single_track_m = [[300.0, 1700.0]]
terminal = "scissors"
[rolling_stock]
name = "lrv"
length_m = 90.0
[timetable]
trains_per_direction = 2
dwell_s = 30.0
layover_s = 120.0
[[schemes]]
type = "fixed-block"
[[schemes]]
type = "moving-block-worst-case"
[[schemes]]
type = "moving-block-statistical"
sbd_config = "{STUDIES / 'sbd' / 'thurston_table2.toml'}"
[[schemes]]
type = "moving-block-adhesion"
sbd_config = "{STUDIES / 'sbd' / 'thurston_table5.toml'}"
[adhesion]
zones = [{{ start_m = 1200.0, end_m = 1350.0, kind = "lubricated", level = 0.8 }}]
"""


@pytest.mark.parametrize("index", range(4))
def test_every_passenger_scheme_runs_single_track_into_a_terminal(tmp_path: Path,
                                                                  index: int) -> None:
    """Single track from the first station's loop to the second's, a scissors terminal:
    under each scheme both trains run up, turn back and run down, nothing unsafe."""
    path = tmp_path / "study.toml"
    path.write_text(EVERY_SCHEME, encoding="utf-8")
    study = load_study(path)
    records = simulate(run_spec(study, plans_of(study)[index], 600.0))
    assert records.failure == "" and records.overruns == 0
    assert sorted(r.train for r in records.run_times) == [
        "down_000", "down_001", "up_000", "up_001"]
    assert records.fleet_size >= 2
