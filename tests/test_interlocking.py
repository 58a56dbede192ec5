"""The interlocking on small hand-made track graphs (traci_control.interlocking, no SUMO).

Positions are route positions in m.  Layouts:

* ``PASSING``: loops at A and B (one-way tracks ``aE``/``aW`` and ``bE``/``bW``) and the single
  track ``m`` (bidi ``m``/``-m``) between them.
* ``NARROW``: single track ``m1``, a one-track platform ``p``, single track ``m2``, all bidi,
  with a siding at each end of the platform (so its ends are switches): two trains can meet
  nowhere, and each may walk into the other.
* ``LONG``: as ``PASSING``, the single track in two sections joined by a plain junction.
* ``MERGE``: tracks ``x`` and ``y`` merge onto ``z``.
"""

from __future__ import annotations

import math
from typing import Final

import pytest

from capacity.model.track_graph import (
    Junction,
    JunctionKind,
    Movement,
    Section,
    TrackGraph,
    single_track_runs,
)
from traci_control.interlocking import (
    Deadlock,
    Interlocking,
    InterlockingState,
    TrainOnRoute,
)


def _graph(sections: dict[str, tuple[tuple[str, ...], float]],
           junctions: dict[str, list[tuple[str, str]]], plain: tuple[str, ...] = ()
           ) -> TrackGraph:
    """Sections by id (edges, length) and junctions by id (movements): switches, except
    the ``plain`` ones."""
    return TrackGraph.of(
        [Section(k, edges, length) for k, (edges, length) in sections.items()],
        [Junction(j, JunctionKind.PLAIN if j in plain else JunctionKind.SWITCH,
                  tuple(Movement(j, a, b) for a, b in moves))
         for j, moves in junctions.items()])


PASSING: Final = _graph(
    {"aE": (("aE",), 300.0), "aW": (("aW",), 300.0), "m": (("-m", "m"), 1000.0),
     "bE": (("bE",), 300.0), "bW": (("bW",), 300.0)},
    {"JA": [("aE", "m"), ("-m", "aW")], "JB": [("m", "bE"), ("bW", "-m")]})
EAST: Final = ("aE", "m", "bE")
WEST: Final = ("bW", "-m", "aW")

NARROW: Final = _graph(
    {"m1": (("-m1", "m1"), 1000.0), "p": (("-p", "p"), 300.0), "m2": (("-m2", "m2"), 1000.0),
     "s1": (("s1",), 100.0), "s2": (("s2",), 100.0)},
    {"J1": [("m1", "p"), ("-p", "-m1"), ("m1", "s1")],
     "J2": [("p", "m2"), ("-m2", "-p"), ("s2", "m2")]})

LONG: Final = _graph(  # PASSING with the single track in two sections, ma and mb
    {"aE": (("aE",), 300.0), "aW": (("aW",), 300.0), "ma": (("-ma", "ma"), 500.0),
     "mb": (("-mb", "mb"), 500.0), "bE": (("bE",), 300.0), "bW": (("bW",), 300.0)},
    {"JA": [("aE", "ma"), ("-ma", "aW")], "JM": [("ma", "mb"), ("-mb", "-ma")],
     "JB": [("mb", "bE"), ("bW", "-mb")]}, plain=("JM",))

MERGE: Final = _graph(
    {"x": (("x",), 1000.0), "y": (("y",), 1000.0), "z": (("z",), 1000.0)},
    {"J": [("x", "z"), ("y", "z")]})


def train(graph: TrackGraph, name: str, route: tuple[str, ...], front_m: float,
          length_m: float = 100.0, horizon_m: float = 500.0, standing: bool = False
          ) -> TrainOnRoute:
    return TrainOnRoute(name, graph.route(route), front_m, front_m - length_m, horizon_m,
                        standing)


def test_runs_are_the_single_track_between_passing_places() -> None:
    assert single_track_runs(PASSING) == (frozenset({"m"}),)
    assert sorted(map(sorted, single_track_runs(NARROW))) == [["m1"], ["m2"], ["p"]]


def test_opposing_trains_never_both_enter_single_track() -> None:
    """Both stand before the single track: the first (timetable order) gets it, the other
    waits at its start."""
    lock = Interlocking(PASSING)
    east, west = train(PASSING, "E", EAST, 290.0), train(PASSING, "W", WEST, 290.0)
    _, grants = lock.step(InterlockingState(), [east, west])
    assert grants["E"].limit_m == float("inf")
    assert grants["W"].limit_m == 300.0 and grants["W"].waits_for == {"E"}
    _, grants = lock.step(InterlockingState(), [west, east])
    assert grants["W"].limit_m == float("inf") and grants["E"].limit_m == 300.0


@pytest.mark.parametrize("east_front_m", [50.0, 290.0, 400.0, 900.0, 1290.0, 1390.0])
@pytest.mark.parametrize("west_front_m", [50.0, 290.0, 299.0])
def test_a_waiting_train_stays_out_until_the_run_is_clear(east_front_m: float,
                                                          west_front_m: float) -> None:
    """E enters first and runs on; W's limit stays at the entry of the single track until
    E's tail has left it (E's tail at 1300 m is the end of m on E's route)."""
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E", EAST, 290.0)])
    east = train(PASSING, "E", EAST, east_front_m)
    state, grants = lock.step(state, [east, train(PASSING, "W", WEST, west_front_m)])
    if 200.0 < east_front_m < 1400.0:  # any of E on m (tail = front - 100 m)
        assert grants["W"].limit_m == 300.0
    assert grants["E"].limit_m == float("inf")


def test_the_lock_goes_with_the_last_holder() -> None:
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E", EAST, 290.0)])
    state, _ = lock.step(state, [train(PASSING, "E", EAST, 1350.0)])  # tail still on m
    assert state.locks
    state, grants = lock.step(state, [train(PASSING, "E", EAST, 1450.0),
                                      train(PASSING, "W", WEST, 290.0)])
    assert grants["W"].limit_m == float("inf")
    assert state.locks[0].holders == {"W"}


def test_the_whole_single_track_is_locked_not_just_the_next_section() -> None:
    """E has entered ``ma`` and holds nothing of ``mb`` yet (a short horizon); W may not
    enter ``mb`` from the other end: the run ma + mb is locked for E's direction."""
    lock = Interlocking(LONG)
    assert single_track_runs(LONG) == (frozenset({"ma", "mb"}),)
    east = train(LONG, "E", ("aE", "ma", "mb", "bE"), 350.0, horizon_m=100.0)
    west = train(LONG, "W", ("bW", "-mb", "-ma", "aW"), 290.0, horizon_m=100.0)
    state, grants = lock.step(InterlockingState(), [east, west])
    assert "mb" not in {lock.graph.section_of(e).id for e in state.holds["E"].edges}
    assert grants["W"].limit_m == 300.0 and grants["W"].waits_for == {"E"}


def test_trains_the_same_way_share_the_lock() -> None:
    """Following is the signalling scheme's business, not the interlocking's."""
    lock = Interlocking(PASSING)
    lead, follower = train(PASSING, "E1", EAST, 800.0), train(PASSING, "E2", EAST, 290.0)
    state, grants = lock.step(InterlockingState(), [lead, follower])
    assert grants["E2"].limit_m == float("inf")
    assert state.locks[0].holders == {"E1", "E2"}


def test_a_train_waiting_first_is_not_overtaken_by_the_next_one_the_lock_s_way() -> None:
    """E1 holds the single track; W waits for it; E2, after W in the timetable, may not join
    E1's lock (it would keep W out for as long as trains come east), but E0, before W, may."""
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E1", EAST, 800.0)])
    trains = [train(PASSING, "E0", EAST, 290.0), train(PASSING, "E1", EAST, 900.0),
              train(PASSING, "W", WEST, 290.0), train(PASSING, "E2", EAST, 250.0)]
    state, grants = lock.step(state, trains)
    assert grants["W"].limit_m == 300.0 and grants["W"].waits_for == {"E0", "E1"}
    assert grants["E0"].limit_m == float("inf")
    assert grants["E2"].limit_m == 300.0 and grants["E2"].waits_for == {"W"}


def test_a_train_standing_at_its_limit_does_not_take_the_piece_beyond() -> None:
    """W stands with its front at the start of the held single track (within the
    controller's tolerance): it is not on ``-m`` and gets no hold of it."""
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E", EAST, 400.0)])
    west = train(PASSING, "W", WEST, 300.0 + 1e-6, standing=True)
    state, grants = lock.step(state, [train(PASSING, "E", EAST, 400.0), west])
    assert grants["W"].limit_m == 300.0
    assert "-m" not in state.holds["W"].edges


def test_a_merge_waits_until_the_other_tail_clears_the_junction() -> None:
    lock = Interlocking(MERGE)
    on_x = train(MERGE, "X", ("x", "z"), 1050.0)  # tail at 950: across the junction
    on_y = train(MERGE, "Y", ("y", "z"), 990.0)
    _, grants = lock.step(InterlockingState(), [on_x, on_y])
    assert grants["Y"].limit_m == 1000.0 and grants["Y"].waits_for == {"X"}
    cleared = train(MERGE, "X", ("x", "z"), 1150.0)
    _, grants = lock.step(InterlockingState(), [cleared, on_y])
    assert grants["Y"].limit_m == float("inf")


def _facing_each_other(standing: bool) -> list[TrainOnRoute]:
    """E on the platform wanting m2, W on m2 wanting the platform."""
    east = train(NARROW, "E", ("m1", "p", "m2"), 1290.0, standing=standing)
    west = train(NARROW, "W", ("-m2", "-p", "-m1"), 990.0, standing=standing)
    return [east, west]


def test_trains_waiting_for_each_other_are_a_named_deadlock() -> None:
    with pytest.raises(Deadlock, match="E, W") as caught:
        Interlocking(NARROW).step(InterlockingState(), _facing_each_other(standing=True))
    assert set(caught.value.sections) == {"m2", "p"}


def test_no_deadlock_while_a_train_still_moves() -> None:
    _, grants = Interlocking(NARROW).step(InterlockingState(), _facing_each_other(False))
    assert grants["E"].waits_for == {"W"} and grants["W"].waits_for == {"E"}


def test_a_reservation_ahead_is_kept_against_a_train_walking_first() -> None:
    """E reserved the single track ahead; W, first in the next step's order, may not take it."""
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E", EAST, 290.0)])
    _, grants = lock.step(state, [train(PASSING, "W", WEST, 290.0),
                                  train(PASSING, "E", EAST, 295.0)])
    assert grants["W"].limit_m == 300.0
    assert grants["E"].limit_m == float("inf")


def test_no_train_is_put_on_track_another_holds_or_locks_the_other_way() -> None:
    """E holds the start of the single track ``m`` (and so its lock): W may not be put on ``m``
    anywhere, not even far from E; a second train east may be put behind E (same way)."""
    lock = Interlocking(PASSING)
    state, _ = lock.step(InterlockingState(), [train(PASSING, "E", EAST, 350.0)])
    west = PASSING.route(WEST)
    assert lock.refuses(state, "W", [p for p in west if p.section == "m"])
    assert not lock.refuses(state, "W", [p for p in west if p.section == "bW"])
    assert not lock.refuses(state, "E2", [p for p in PASSING.route(EAST) if p.section == "aE"]
                            ) or "aE" in {PASSING.section_of(e).id for e in state.holds["E"].edges}


def test_a_refused_train_stops_clear_of_the_junction() -> None:
    """With a 50 m clearance W stops 50 m short of the single track (the fouling point) and
    looks that much further ahead; a train already inside the clearance stops at the track."""
    lock = Interlocking(PASSING, clearance_m=50.0)
    east = train(PASSING, "E", EAST, 290.0)
    _, grants = lock.step(InterlockingState(), [east, train(PASSING, "W", WEST, 200.0,
                                                            horizon_m=60.0)])
    assert grants["W"].limit_m == 250.0
    _, grants = lock.step(InterlockingState(), [east, train(PASSING, "W", WEST, 280.0)])
    assert grants["W"].limit_m == 300.0


def _on(name: str, route: tuple[str, ...], front_m: float, service: str,
        horizon_m: float = 500.0) -> TrainOnRoute:
    return TrainOnRoute(name, MERGE.route(route), front_m, front_m - 100.0, horizon_m,
                        route=service)


@pytest.mark.parametrize("follow_tail", [True, False])
def test_a_train_of_another_service_ahead_is_followed(follow_tail: bool) -> None:
    """B (from y) is 350 m into z; A (from x) has just passed the merge onto z behind it:
    moving block follows B's tail (1000 + 250), fixed block stays out of A's next piece, so
    with A already on z it follows the tail too; A approaching z stops short of it."""
    lock = Interlocking(MERGE, clearance_m=50.0, follow_tail=follow_tail)
    b = _on("B", ("y", "z"), 1350.0, "branch")
    _, grants = lock.step(InterlockingState(), [b, _on("A", ("x", "z"), 1100.0, "trunk")])
    assert grants["A"].limit_m == 1250.0 and grants["A"].waits_for == {"B"}
    _, grants = lock.step(InterlockingState(), [b, _on("A", ("x", "z"), 700.0, "trunk")])
    assert grants["A"].limit_m == (1250.0 if follow_tail else 950.0)


def test_at_a_merge_the_train_that_holds_the_track_first_goes_first() -> None:
    """A and B both approach z; B, first in the timetable, holds z: A waits short of it."""
    lock = Interlocking(MERGE, clearance_m=50.0)
    _, grants = lock.step(InterlockingState(), [_on("B", ("y", "z"), 800.0, "branch"),
                                                   _on("A", ("x", "z"), 900.0, "trunk")])
    assert grants["B"].limit_m == float("inf")
    assert grants["A"].limit_m == 950.0 and grants["A"].waits_for == {"B"}


def test_trains_of_one_service_are_left_to_the_signalling_scheme() -> None:
    lock = Interlocking(MERGE, clearance_m=50.0)
    _, grants = lock.step(InterlockingState(), [_on("B", ("x", "z"), 1350.0, "trunk"),
                                               _on("A", ("x", "z"), 1100.0, "trunk")])
    assert grants["A"].limit_m == float("inf")


def test_a_train_following_another_service_claims_the_track_behind_it() -> None:
    """A (from x) follows B (from y) onto z; C, from y after both, may not merge in between:
    A's walk claimed z though it stops at B's tail."""
    lock = Interlocking(MERGE, clearance_m=50.0)
    _, grants = lock.step(InterlockingState(), [
        _on("B", ("y", "z"), 1350.0, "branch"), _on("A", ("x", "z"), 900.0, "trunk"),
        _on("C", ("y", "z"), 800.0, "branch2")])
    assert grants["A"].limit_m == 1250.0
    assert grants["C"].limit_m == 950.0 and "A" in grants["C"].waits_for


#: A terminal platform: track ``a`` into the stub ``s`` (bidi ``s``/``-s``) ending at a buffer.
STUB: Final = _graph(
    {"a": (("a",), 1000.0), "s": (("-s", "s"), 300.0), "b": (("b",), 1000.0)},
    {"J": [("a", "s"), ("-s", "b")]})
INTO_STUB: Final = ("a", "s")
OUT_OF_STUB: Final = ("-s", "b")


def test_a_stub_holds_one_train_even_one_the_same_way() -> None:
    """Two trains the same way into a terminal platform: on an ordinary single-track run the
    second joins the first's lock and follows it in (the signalling scheme spaces them); on a
    stub it waits at the stub's start (it could not come out again past the first)."""
    first = train(STUB, "t1", INTO_STUB, 1250.0)
    second = train(STUB, "t2", INTO_STUB, 900.0)
    plain = Interlocking(STUB)
    stub = Interlocking(STUB, stubs=frozenset({"s"}))
    _, grants = plain.step(InterlockingState(), [first, second])
    assert grants["t2"].limit_m == math.inf
    _, grants = stub.step(InterlockingState(), [first, second])
    assert grants["t2"].limit_m == pytest.approx(1000.0) and grants["t2"].waits_for == {"t1"}


def test_a_stub_is_free_again_once_its_train_has_left() -> None:
    """The train leaving the stub the other way releases it once its tail is out."""
    leaving = train(STUB, "t1", OUT_OF_STUB, 450.0)  # tail 50 m into ``b``
    arriving = train(STUB, "t2", INTO_STUB, 900.0)
    stub = Interlocking(STUB, stubs=frozenset({"s"}))
    _, grants = stub.step(InterlockingState(), [leaving, arriving])
    assert grants["t2"].limit_m == math.inf
    still_in = train(STUB, "t1", OUT_OF_STUB, 320.0, length_m=100.0)  # tail in the stub
    _, grants = stub.step(InterlockingState(), [still_in, arriving])
    assert grants["t2"].limit_m == pytest.approx(1000.0)


#: Plain track: ``p`` and ``q`` joined by a plain junction (a signal, no switch).
PLAIN: Final = _graph({"p": (("p",), 1000.0), "q": (("q",), 1000.0)}, {"J": [("p", "q")]},
                      plain=("J",))


def test_behind_another_service_on_plain_track_a_train_stops_at_the_section() -> None:
    """Fixed block, a train of another route on ``q``: the follower stops at ``q``'s start,
    not the clearance short of it (no switch there to keep clear of)."""
    ahead = TrainOnRoute("a", PLAIN.route(("p", "q")), 1500.0, 1400.0, 500.0, route="r1")
    behind = TrainOnRoute("b", PLAIN.route(("p", "q")), 700.0, 600.0, 500.0, route="r2")
    interlocking = Interlocking(PLAIN, clearance_m=50.0, follow_tail=False)
    _, grants = interlocking.step(InterlockingState(), [ahead, behind])
    assert grants["b"].limit_m == pytest.approx(1000.0) and grants["b"].waits_for == {"a"}


def test_a_train_fouls_a_merge_but_not_a_facing_switch() -> None:
    """PASSING, 50 m clearance: E leaves loop track aE onto the single track m (a merge: W's
    movement -m -> aW passes between two other sections), so it stops 50 m short of m
    (250 m); it enters loop B at a facing switch (W's bW -> -m enters the section E stands
    on), so it stops at bE itself (1300 m).  The same for W the other way."""
    lock = Interlocking(PASSING, clearance_m=50.0)
    for route in (EAST, WEST):
        assert lock.stopping_points_m("", PASSING.route(route)) == (0.0, 250.0, 1300.0)


#: A scissors' diagonal: up track ``a`` (1000 m), a facing switch onto ``d1`` (25 m), the
#: diamond with the other diagonal ``e1`` -> ``e2``, ``d2`` (25 m), the platform ``p``.
SCISSORS: Final = TrackGraph.of(
    [Section(k, (k,), n) for k, n in (("a", 1000.0), ("a2", 300.0), ("d1", 25.0),
                                      ("d2", 25.0), ("p", 250.0), ("e1", 25.0), ("e2", 25.0))],
    [Junction("S", JunctionKind.SWITCH, (Movement("S", "a", "d1"), Movement("S", "a", "a2"))),
     Junction("X", JunctionKind.CROSSING, (Movement("X", "d1", "d2"), Movement("X", "e1", "e2"))),
     Junction("P", JunctionKind.SWITCH, (Movement("P", "d2", "p"),))],
    foes=frozenset({frozenset({Movement("X", "d1", "d2"), Movement("X", "e1", "e2")})}))
DIAGONAL: Final = ("a", "d1", "d2", "p")


@pytest.mark.parametrize(("signals_m", "stops_m"), [
    ((), (0.0, 975.0, 975.0, 1050.0)),  # the diamond's fouling point, before the switch
    ((1000.0,), (0.0, 1000.0, 1000.0, 1050.0)),  # the home signal at the switch
])
def test_a_home_signal_within_the_clearance_is_the_stopping_point(
        signals_m: tuple[float, ...], stops_m: tuple[float, ...]) -> None:
    """Refused the diamond (d2 begins there, 1025 m), a train stops 50 m short of it, which
    also holds for d1 (the lowest stopping point from a piece on); with the home signal at
    the facing switch (1000 m, within those 50 m and a junction before the diamond) it stops
    at the signal.  The walk takes d1 only once that point is within the horizon."""
    lock = Interlocking(SCISSORS, clearance_m=50.0, signals_m={"up": signals_m})
    t = TrainOnRoute("T", SCISSORS.route(DIAGONAL), 500.0, 400.0, 490.0, route="up")
    assert lock.stopping_points_m("up", t.pieces) == stops_m
    state, _ = lock.step(InterlockingState(), [t])
    assert ("d1" in state.holds["T"].edges) == (stops_m[1] <= 990.0)
