"""Single track on real libsumo: the interlocking keeps opposing trains apart, the starter
signal keeps trains out of occupied track, and a timetable that cannot work ends in a named
deadlock (docs/models/interlocking.md)."""

from __future__ import annotations

import re
from collections.abc import Iterator

import pytest

from capacity.model.track_graph import TrackGraph, single_track_runs
from capacity.run.plans import run_spec
from capacity.run.spec import RunSpec, built_network
from capacity.run.sweep import plans_of
from capacity.study.schema import Study
from networks.track_graph import track_graph
from traci_control.simulation import Simulation, run, sumo_session

pytestmark = pytest.mark.integration

#: 6 km, stations at 0, 3000 and 6000 m; a 200 m passing loop at 2000-2200 m, no station in it
LOOP_LINE = {"n_stations": 3, "station_spacing_m": 3000.0, "exit_track_m": 1500.0,
             "single_track_m": [[300.0, 2000.0], [2200.0, 5700.0]]}


def _study(kind: str, length_m: float, trains: int,
           directions: tuple[str, ...] = ("up", "down")) -> Study:
    return Study.model_validate({
        "network": LOOP_LINE,
        "rolling_stock": {"name": "lrv", "length_m": length_m},
        "timetable": {"trains_per_direction": trains, "dwell_s": 20.0,
                      "directions": list(directions), "stop_at_stations": True},
        "schemes": [{"type": kind}],
    })


def _spec(study: Study, headway_s: float) -> RunSpec:
    return run_spec(study, plans_of(study)[0], headway_s)


def _between(graph: TrackGraph, a: frozenset[str], b: frozenset[str]) -> set[str]:
    """The sections (the loop's tracks) reached from run ``a`` and from run ``b`` without
    entering either run."""
    def reach(start: frozenset[str]) -> set[str]:
        seen: set[str] = set()
        todo = [*start]
        while todo:
            here = todo.pop()
            for j in graph.junctions:
                for m in j.movements:
                    ends = {graph.section_of(m.from_edge).id, graph.section_of(m.to_edge).id}
                    if here in ends:
                        todo += [e for e in ends - seen - a - b]
                        seen |= ends - a - b
        return seen
    return reach(a) & reach(b)


def _sections_under(graph: TrackGraph, edges: tuple[str, ...], front_m: float,
                    tail_m: float) -> set[str]:
    return {p.section for p in graph.route(edges) if p.end_m > tail_m and p.start_m < front_m}


def _occupancy(spec: RunSpec) -> Iterator[dict[str, set[str]]]:
    """Each step: the directions on each section (from the controller's live records)."""
    net = built_network(spec)
    graph = track_graph(net.net_file, net.additional_file)
    with sumo_session(spec, net) as tracks:
        sim = Simulation(spec, tracks, graph=graph)
        while not sim.done:
            sim.step()
            on: dict[str, set[str]] = {}
            for vid in [v for d in tracks for v in _live(sim, d, spec)]:
                train = sim.controller.train(vid)
                for s in _sections_under(graph, tracks[train.direction].edges, train.front_m,
                                         train.front_m - train.length_m):
                    on.setdefault(s, set()).add(train.direction)
            yield on


def _live(sim: Simulation, direction: str, spec: RunSpec) -> list[str]:
    names = [f"{direction}_{k:03d}" for k in range(spec.timetable.trains_per_direction)]
    out = []
    for vid in names:
        try:
            sim.controller.train(vid)
        except KeyError:
            continue
        out.append(vid)
    return out


@pytest.mark.parametrize("kind", ["fixed-block", "moving-block-worst-case"])
def test_opposing_trains_never_share_a_single_track_section(kind: str) -> None:
    """Three trains each way, the directions leaving together: they meet (at the loop, which
    holds one train each way), but never on the single track."""
    study = _study(kind, 90.0, 3)
    spec = _spec(study, 600.0)
    net = built_network(spec)
    graph = track_graph(net.net_file, net.additional_file)
    runs = single_track_runs(graph)
    assert len(runs) == 2
    loop = _between(graph, *runs)
    both_on_a_run = 0
    met = False
    for on in _occupancy(spec):
        for run_sections in runs:
            directions = set().union(*(on.get(s, set()) for s in run_sections))
            both_on_a_run += len(directions) > 1
        met |= {"up", "down"} <= set().union(*(on.get(s, set()) for s in loop))
    assert both_on_a_run == 0 and met


def test_a_train_waits_at_the_starter_and_the_wait_is_delay() -> None:
    """Due 10 s after the first, the second train may not be put on the track while the
    first is still on the first station's section: it is held at its starter (counted on
    that section), then behind the first train's block, and its run time, from its scheduled
    departure, is longer."""
    records = run(_spec(_study("fixed-block", 90.0, 2, ("up",)), 10.0))
    times = {r.train: r.run_time_s for r in records.run_times}
    first = records.tracks["up"].edges[0]
    assert times["up_001"] > times["up_000"] + 30.0
    assert records.held_s.get(first, 0.0) > 0.0


def test_trains_that_fill_the_loop_from_both_sides_end_in_a_named_deadlock() -> None:
    """Two trains each way a minute apart under fixed block: the first of each meet at the loop
    while the second of each follows onto the single track behind: nobody can move."""
    records = run(_spec(_study("fixed-block", 90.0, 2), 60.0))
    assert re.search(r"deadlock: trains (?=.*down_001)(?=.*up_001)", records.failure)


def test_trains_longer_than_the_loop_end_in_a_named_deadlock() -> None:
    """A 243.84 m train does not fit in the 200 m loop: each train's tail still locks the single
    track behind it while its front waits for the one ahead, held by the other train."""
    records = run(_spec(_study("moving-block-worst-case", 243.84, 1), 600.0))
    assert "deadlock: trains down_000, up_000 wait for each other on sections" in records.failure
    assert not records.run_times
