"""The controller with the interlocking on a hand-made passing loop, through the kinematic
stand-in for SUMO (tests/kinematic_port.py): opposing trains share the single track one at a
time, the starter signal holds a train out of an occupied section, and both trains get
through.  The same rules on real libsumo: tests/test_single_track_sumo.py."""

from __future__ import annotations

from typing import Final

import pytest

from capacity.braking.onboard import ServiceBrakingModel
from capacity.braking.reach import ReachTable
from capacity.model.track import Station, TrackDatabase
from capacity.model.track_graph import Junction, JunctionKind, Movement, Section, TrackGraph
from tests.kinematic_port import KinematicPort
from traci_control.controller import Controller, ControlRules, TrainTypes
from traci_control.route_authority import RouteAuthority
from traci_control.schemes import MovingBlock
from traci_control.supervision import ModelSupervision

DT_S: Final = 1.0
SERVICE_MPS2: Final = 1.0
TOP_MPS: Final = 15.0
LENGTH_M: Final = 50.0
# loops A and B (one-way tracks) at either end of the 1000 m single track m / -m
GRAPH: Final = TrackGraph.of(
    [Section("aE", ("aE",), 300.0), Section("aW", ("aW",), 300.0),
     Section("m", ("-m", "m"), 1000.0), Section("bE", ("bE",), 300.0),
     Section("bW", ("bW",), 300.0)],
    [Junction("JA", JunctionKind.SWITCH, (Movement("JA", "aE", "m"), Movement("JA", "-m", "aW"))),
     Junction("JB", JunctionKind.SWITCH, (Movement("JB", "m", "bE"), Movement("JB", "bW", "-m")))])
ROUTES: Final = {"east": ("aE", "m", "bE"), "west": ("bW", "-m", "aW")}


def _track(direction: str) -> TrackDatabase:
    """A 1600 m route, 15 m/s, flat; the first station's stop 200 m in, the last at 1500 m."""
    stations = (Station(f"{direction}1", "first", 200.0, 100.0),
                Station(f"{direction}2", "last", 1500.0, 1400.0))
    return TrackDatabase(direction, ROUTES[direction], (0.0, 300.0, 1300.0), 1600.0, (0.0,),
                         (TOP_MPS,), (0.0,), (0.0,), stations)


def _controller(port: KinematicPort, priorities: tuple[tuple[str, int], ...] = ()
                ) -> Controller:
    tracks = {d: _track(d) for d in ROUTES}
    model = ServiceBrakingModel(SERVICE_MPS2, DT_S)
    routes = RouteAuthority.of(GRAPH, tracks, [ReachTable.of(model, TOP_MPS)], [1.0], TOP_MPS,
                               DT_S)
    assert routes is not None
    return Controller(tracks, {d: MovingBlock(0.0) for d in tracks},
                      ModelSupervision([model], (2.0,)),
                      ControlRules(DT_S, 0.0, False, 0.05, priorities),
                      TrainTypes((SERVICE_MPS2,), (2.0,)), routes, port)


def _on_single_track(controller: Controller, vehicle_id: str) -> bool:
    train = controller.train(vehicle_id)
    return train.front_m > 300.0 and train.front_m - train.length_m < 1300.0


def _run(depart_west_s: float, priorities: tuple[tuple[str, int], ...] = ()
         ) -> tuple[list[tuple[bool, bool]], dict[str, float]]:
    """East leaves at 0 s, West at ``depart_west_s``; each step whether each is on ``m``, and
    the time each reached its last station (the front past 1500 m)."""
    port = KinematicPort(1.0, 2.0, DT_S)
    controller = _controller(port, priorities)
    occupancy, arrived = [], {}
    for k in range(400):
        time_s = k * DT_S
        for vid, direction, depart_s in (("E", "east", 0.0), ("W", "west", depart_west_s)):
            if vid not in port.speeds_mps and vid not in arrived and time_s >= depart_s:
                port.add(vid)
                controller.admit(vid, direction, depart_s, 200.0, LENGTH_M)
        port.step()
        controller.step(time_s)
        for vid in list(port.speeds_mps):
            if controller.train(vid).front_m >= 1500.0:
                arrived[vid] = time_s
                port.remove(vid)
                controller.retire(vid)
        live = set(port.speeds_mps)
        occupancy.append(tuple(v in live and _on_single_track(controller, v) for v in "EW"))
    return occupancy, arrived


def test_opposing_trains_take_the_single_track_in_turn() -> None:
    occupancy, arrived = _run(depart_west_s=0.0)
    assert not any(east and west for east, west in occupancy)
    assert any(east for east, _ in occupancy) and any(west for _, west in occupancy)
    assert set(arrived) == {"E", "W"}
    assert arrived["W"] > arrived["E"]  # East first: earlier in the timetable (by id at a tie)


def test_a_priority_service_takes_the_single_track_first() -> None:
    """West given priority goes first although East is as early (and first by id)."""
    occupancy, arrived = _run(depart_west_s=0.0, priorities=(("west", 1),))
    assert not any(east and west for east, west in occupancy)
    assert arrived["E"] > arrived["W"]


def test_a_train_the_single_track_is_free_for_runs_unhindered() -> None:
    _, alone = _run(depart_west_s=10_000.0)
    _, both = _run(depart_west_s=0.0)
    assert both["E"] == alone["E"]


def test_the_starter_holds_a_train_until_the_one_before_has_cleared() -> None:
    """E stands at the first station until 30 s: E2, due at 5 s, is not put on the track
    behind it until E's tail has left the section of the first station (aE, 0-300 m): its MA
    would lie behind its front, then the section is held by E."""
    port = KinematicPort(1.0, 2.0, DT_S)
    controller = _controller(port)
    port.add("E")
    controller.admit("E", "east", 30.0, 200.0, LENGTH_M)
    admitted, tails = [], []
    for k in range(60):
        port.step()
        controller.step(k * DT_S)
        admitted.append(controller.admits("E2", "east", 5.0, LENGTH_M, 0))
        tails.append(controller.train("E").front_m - LENGTH_M)
    first = admitted.index(True)
    assert first > 30 and all(admitted[first:])
    assert tails[first - 1] < 300.0 <= tails[first]


def test_a_departure_calls_its_route_as_early_as_an_arrival_at_the_top_speed() -> None:
    """The call ahead is the horizon at the top speed over that speed: at 15 m/s with 1 m/s^2
    and a 1 s step, v_ahead = 15 m/s, reach 15^2 / 2 + 15 = 127.5 m (the table's top entry),
    2 steps 30 m, 10 m margin: 167.5 m, 11.2 s.  Less the time to draw up from a standstill
    to the first stopping point ahead (sqrt(2 d / a)): 50 m short of the merge onto the single
    track (its fouling point, 250 m) 10 s; 1050 m short of loop B (1300 m) more than the lead,
    so 0; beyond the last junction nothing to draw up to."""
    tracks = {d: _track(d) for d in ROUTES}
    table = ReachTable.of(ServiceBrakingModel(SERVICE_MPS2, DT_S), TOP_MPS)
    routes = RouteAuthority.of(GRAPH, tracks, [table], [1.0], TOP_MPS, DT_S)
    assert routes is not None
    lead_s = 167.5 / 15.0
    assert routes.call_ahead_s(0, "east", 200.0) == pytest.approx(lead_s - 10.0)
    assert routes.call_ahead_s(0, "east", 250.0) == 0.0
    assert routes.call_ahead_s(0, "east", 1400.0) == pytest.approx(lead_s)
