"""Single track with passing loops on the generated line (``single_track_m``), built and read back.

The example line is the default 16-station corridor (a station every 1609.344 m) with single
track from 2000 m to 5000 m (Stations 3 and 4 on it) and from 7000 m to 12000 m (Stations 6, 7
and 8), 1000 m blocks: loops around Station 2, Station 5 and from 12000 m on. Routes are
chainage exactly (explicit lengths) plus SUMO's 0.1 m lane at every junction passed. The tests
marked nothing build the net with netconvert once (module fixture, ~0.5 s), as
test_network_build does; none runs SUMO.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import xml.etree.ElementTree as ET
from itertools import pairwise
from pathlib import Path
from typing import Final

import pytest
import sumolib
from lrt_corridors import xml_digest

from capacity.model.track import TrackDatabase
from capacity.model.track_graph import JunctionKind, TrackGraph
from capacity.run.plans import corridor_of
from capacity.study.schema import Study
from capacity_cli import main
from networks.build import BuiltNetwork, build_network, cache_key, netconvert_options
from networks.lrt import CorridorSpec, corridor_layout, plain_xml_texts
from networks.single_track import SWITCH_LENGTH_M, shared_signals_m
from networks.track_graph import track_graph
from networks.trackdb import track_database
from traci_control.interlocking import single_track_runs

INTERVALS_M: Final = ((2000.0, 5000.0), (7000.0, 12000.0))
BLOCK_M: Final = 1000.0
EXAMPLE: Final = CorridorSpec(name="single", single_track_m=INTERVALS_M, block_length_m=BLOCK_M)
PLATFORM_M: Final = 250.0
JUNCTION_LANE_M: Final = 0.1  # SUMO's internal lane at a junction (minimal junction shapes)
LENGTH_TOL_M: Final = 1e-6  # 6-decimal lengths in the net
SINGLE_TRACK_STATIONS: Final = (3, 4, 6, 7, 8)
TURNOUT_RADIUS_M: Final = 139.6  # networks.single_track.turnout_offset_m, 4 m over 50 m
SPECS: Final = {  # double-track corridors whose outputs must not change
    "default": CorridorSpec(),
    "blocks": CorridorSpec(block_length_m=1077.1885),
    "offsets": CorridorSpec(signal_offsets_m=(0.0, 700.0, 1608.344, 4000.0)),
    "sections": CorridorSpec(
        name="sections", line_length_m=4000.0, n_stations=3, station_spacing_m=2000.0,
        exit_track_m=500.0, speed_limits=((500.0, 1200.0, 60.0 / 3.6),),
        gradients=((300.0, 900.0, 2.0), (2400.0, 3000.0, -1.5)), curves=((2400.0, 2900.0, 500.0),),
        block_length_m=700.0,
    ),
    "positions": CorridorSpec(
        line_length_m=3200.0, n_stations=3, station_positions_m=(0.0, 1500.0, 3200.0),
        station_dwell_s=(0.0, 45.0, 20.0), block_length_m=800.0,
    ),
}  # fmt: skip
# (plain XML + routes, repr, cache key) digests from the generator before single_track_m
# existed (HEAD 4d687bf, SUMO 1.28.0): plain XML, network cache keys and run keys (which hash
# the repr) of double-track lines stay as they were.
BEFORE: Final = {
    "default": ("6343d2a7a79792f2", "3d5635e5b15ee4c1", "b7487f5014d5d33f"),
    "blocks": ("7169602197ba1e33", "8f8e21b595cfd3b0", "11cd5b6ad9d3d215"),
    "offsets": ("268abcd0fe40c3fd", "0cf255c6dcb28dbb", "cf7fe2ea1b237010"),
    "sections": ("92c6ef1c4279dfe5", "61550180da977e97", "b449f7b3a71ae9ea"),
    "positions": ("da1b0a143679b32e", "b33cbff859a4cd12", "da2016396138e6f6"),
}


def _in_interval(chainage_m: float) -> bool:
    return any(s - 1e-6 <= chainage_m <= e + 1e-6 for s, e in INTERVALS_M)


# --- before netconvert ------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SPECS))
def test_double_track_outputs_are_unchanged(name: str) -> None:
    """No single track: the plain XML, routes, repr and cache key are the ones from before."""
    spec = SPECS[name]
    repr_digest = hashlib.sha256(repr(spec).encode()).hexdigest()[:16]
    assert (xml_digest(spec), repr_digest, cache_key(spec)) == BEFORE[name]
    assert "bidi" not in plain_xml_texts(spec)[0]


@pytest.mark.parametrize(
    ("intervals", "match"),
    [
        ([["2 km", 5000]], "numbers"),
        (((2000.0, 2030.0),), "at least 50.0 m long"),
        (((2000.0, 5000.0), (5050.0, 8000.0)), "loop of at least 100.0 m"),
        (((7000.0, 12000.0), (2000.0, 5000.0)), "chainage order"),
        (((200.0, 5000.0),), "down platform of Station 1"),
        (((2000.0, 24000.0),), "up platform of Station 16"),
        (((2000.0, 3100.0),), "up platform of Station 3"),
        (((3218.688, 9000.0),), "down platform of Station 3"),  # starts at Station 3
        (((1650.0, 5000.0),), "down platform of Station 2"),  # turnout on Station 2's platform
        (((2000.0, math.inf),), "finite"),
    ],
)
def test_bad_intervals_are_refused_naming_the_field(intervals: object, match: str) -> None:
    """Order, lengths, platforms: every refusal names single_track_m and the problem."""
    with pytest.raises(ValueError, match=rf"^single_track_m: .*{match}"):
        CorridorSpec(single_track_m=intervals)  # type: ignore[arg-type]


def test_a_station_at_an_interval_end_is_on_the_single_track() -> None:
    """Station 4 at the interval's end: its one platform is the up platform before it."""
    spec = CorridorSpec(single_track_m=((2000.0, 4828.032),))
    stops = ET.fromstring(plain_xml_texts(spec)[0]["add"]).findall("trainStop")
    lanes = {s.get("id"): s.get("lane") for s in stops}
    assert lanes["down_st04"] == f"-{lanes['up_st04']}"


def test_listed_signals_of_both_directions_are_shared_on_the_single_track() -> None:
    """signal_offsets_m: each direction's listed signals inside an interval, and its ends."""
    spec = dataclasses.replace(EXAMPLE, block_length_m=None, signal_offsets_m=(0.0, 2500.0))
    up_m = 1.0 + 2500.0  # the starter 1 m beyond Station 1, then 2500 m on
    down_m = spec.line_length_m - 1.0 - 2500.0  # 21639.16 m: on double track, not shared
    assert shared_signals_m(spec) == (2000.0, up_m, 5000.0, 7000.0, 12000.0)
    assert not any(s - 1e-6 <= down_m <= e + 1e-6 for s, e in INTERVALS_M)


def test_a_section_end_may_not_lie_in_a_turnout() -> None:
    """A turnout is one edge: a speed-limit end inside it is refused."""
    with pytest.raises(ValueError, match="single_track_m: a speed-limit or curve section ends"):
        CorridorSpec(single_track_m=INTERVALS_M, speed_limits=((6975.0, 7500.0, 10.0),))


def test_the_study_file_key_reaches_the_corridor() -> None:
    """[network] single_track_m (with units) becomes the corridor's intervals."""
    schemes = [{"type": "moving-block-worst-case"}]
    network = {"single_track_m": [["2 km", 5000], [7000, "12 km"]]}
    study = Study.model_validate({"network": network, "schemes": schemes})
    assert corridor_of(study).single_track_m == INTERVALS_M
    assert corridor_of(Study.model_validate({"schemes": schemes})).single_track_m == ()


def test_a_bad_layout_is_reported_at_the_network_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """validate: a fixed-block study with an impossible single track blames [network]."""
    study = tmp_path / "study.toml"
    study.write_text(
        '[network]\nsingle_track_m = [[200, 5000]]\n[[schemes]]\ntype = "fixed-block"\n'
    )
    assert main(["validate", str(study)]) == 2
    assert "network: single_track_m: interval (200.0, 5000.0)" in capsys.readouterr().err


def test_down_runs_on_the_reverse_twins_of_the_single_track() -> None:
    """Down's route: turnout in, the up edges of the interval reversed as -<id>, turnout out."""
    nodes, edges, routes = corridor_layout(EXAMPLE)
    chainage = {n.node_id: n.chainage_m for n in nodes}
    by_id = {e.edge_id: e for e in edges}
    down = routes["down"]
    for k, (start_m, end_m) in enumerate(reversed(INTERVALS_M)):
        number = len(INTERVALS_M) - k
        first, last = down.index(f"down_single{number}_in"), down.index(f"down_single{number}_out")
        twins = down[first + 1 : last]
        up_edges = [e for e in routes["up"] if start_m <= chainage[by_id[e].from_node] < end_m]
        assert twins == tuple(f"-{e}" for e in reversed(up_edges))
        assert chainage[by_id[down[first]].to_node] == end_m
        assert chainage[by_id[down[last]].from_node] == start_m
        for turnout in (down[first], down[last]):
            assert by_id[turnout].span_m == SWITCH_LENGTH_M
    assert plain_xml_texts(EXAMPLE)[0]["bidi"].split() == [e.bidi_of for e in edges if e.bidi_of]
    assert not any(_in_interval(n.chainage_m) for n in nodes if n.node_id.startswith("down_")
                   and 0.0 < n.chainage_m < EXAMPLE.line_length_m)  # fmt: skip


def test_single_track_signals_are_shared_at_most_a_block_apart_and_off_platforms() -> None:
    """Each interval: a signal at both ends, between them at most 1000 m apart (before moving
    one off a platform), none strictly on a platform; up's rail_signal nodes include them."""
    signals_m = shared_signals_m(EXAMPLE)
    for start_m, end_m in INTERVALS_M:
        inside = [s for s in signals_m if start_m <= s <= end_m]
        assert inside[0] == start_m and inside[-1] == end_m
        assert all(b - a <= BLOCK_M + PLATFORM_M for a, b in pairwise(inside))
    for s_m in EXAMPLE.station_chainages_m:
        assert not any(s_m - PLATFORM_M + 1e-6 < x < s_m - 1e-6 for x in signals_m)
    nodes = corridor_layout(EXAMPLE)[0]
    up_signals_m = {n.chainage_m for n in nodes if n.node_type == "rail_signal"
                    and n.node_id.startswith("up_")}  # fmt: skip
    assert set(signals_m) <= up_signals_m


def test_stops_share_the_single_track_platform() -> None:
    """On the single track down's trainStop is on the twin of up's platform edge, from its start
    (the station node); every station keeps one trainStop per direction."""
    stops = ET.fromstring(plain_xml_texts(EXAMPLE)[0]["add"]).findall("trainStop")
    by_id = {s.get("id"): s for s in stops}
    assert len(by_id) == 2 * EXAMPLE.n_stations
    for n in SINGLE_TRACK_STATIONS:
        up, down = by_id[f"up_st{n:02d}"], by_id[f"down_st{n:02d}"]
        assert down.get("lane") == f"-{up.get('lane')}"
        assert (down.get("startPos"), down.get("endPos")) == ("0", "250")


# --- the built network ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> BuiltNetwork:
    return build_network(EXAMPLE, tmp_path_factory.mktemp("netcache"))


@pytest.fixture(scope="module")
def dbs(built: BuiltNetwork) -> dict[str, TrackDatabase]:
    return {d: track_database(built, d) for d in ("up", "down")}


@pytest.fixture(scope="module")
def graph(built: BuiltNetwork) -> TrackGraph:
    return track_graph(built.net_file, built.additional_file)


def test_netconvert_makes_exactly_the_listed_edges_bidi(built: BuiltNetwork) -> None:
    """Every -<id> is the bidi twin of <id> (sumolib getBidi), with its length; nothing else."""
    assert ("--railway.topology.all-bidi", "true") in pairwise(netconvert_options(EXAMPLE))
    net = sumolib.net.readNet(str(built.net_file))
    listed = set((built.net_file.parent / "single.bidi.txt").read_text().split())
    bidi = {e.getID(): e.getBidi() for e in net.getEdges() if e.getBidi() is not None}
    assert set(bidi) == listed | {f"-{e}" for e in listed}
    for edge_id in listed:
        assert bidi[f"-{edge_id}"].getID() == edge_id
        assert net.getEdge(f"-{edge_id}").getLength() == net.getEdge(edge_id).getLength()


@pytest.mark.parametrize("direction", ["up", "down"])
def test_routes_are_chainage_plus_junction_lanes(
    dbs: dict[str, TrackDatabase], direction: str
) -> None:
    """Entry + line + exit track, plus 0.1 m per junction: down's turnouts add no length."""
    db = dbs[direction]
    expected_m = 400.0 + EXAMPLE.line_length_m + 2500.0 + JUNCTION_LANE_M * len(db.internal_edges)
    assert db.length_m == pytest.approx(expected_m, abs=LENGTH_TOL_M * len(db.edges))


@pytest.mark.parametrize("direction", ["up", "down"])
def test_stops_are_at_their_chainage(dbs: dict[str, TrackDatabase], direction: str) -> None:
    """Stops in running order at 400 m + the chainage run + 0.1 m per junction passed; down's
    on the single track a platform further on (its front at the one platform's down end)."""
    db = dbs[direction]
    numbers = range(1, 17) if direction == "up" else range(16, 0, -1)
    assert [s.station_id for s in db.stations] == [f"{direction}_st{n:02d}" for n in numbers]
    for n, station in zip(numbers, db.stations, strict=True):
        chainage_m = EXAMPLE.station_chainage_m(n)
        run_m = chainage_m if direction == "up" else EXAMPLE.line_length_m - chainage_m
        if direction == "down" and n in SINGLE_TRACK_STATIONS:
            run_m += PLATFORM_M
        passed = sum(s < station.stop_pos_m for s in db.internal_start_m)
        assert station.stop_pos_m == pytest.approx(400.0 + run_m + JUNCTION_LANE_M * passed)
        assert station.stop_pos_m - station.platform_start_m == pytest.approx(PLATFORM_M)


def test_turnouts_are_read_back_as_two_arcs_each(dbs: dict[str, TrackDatabase]) -> None:
    """Down's four turnouts: two arcs each of the designed 139.6 m radius (0.5 %: chords are
    shorter than their arcs, the edge length is its chainage), up stays straight."""
    assert not dbs["up"].curvature_sections
    curves = dbs["down"].curvature_sections
    assert len(curves) == 2 * 2 * len(INTERVALS_M)
    assert all(c.radius_m == pytest.approx(TURNOUT_RADIUS_M, rel=5e-3) for c in curves)


def test_both_directions_pass_the_shared_signals(
    built: BuiltNetwork, dbs: dict[str, TrackDatabase]
) -> None:
    """Each direction's signal list holds every shared signal of the single track (one per
    rail_signal node its route crosses), strictly increasing."""
    for db in dbs.values():
        assert all(b > a for a, b in pairwise(db.signal_positions_m))
    net = sumolib.net.readNet(str(built.net_file))
    for direction, db in dbs.items():
        ends = {net.getEdge(e).getToNode().getID() for e in db.edges}
        shared = {n.node_id for n in corridor_layout(EXAMPLE)[0] if n.node_type == "rail_signal"
                  and _in_interval(n.chainage_m) and n.node_id.startswith("up_")}  # fmt: skip
        assert shared <= ends, direction


def test_track_graph_sees_single_track_switches_and_runs(graph: TrackGraph) -> None:
    """The interval's up edges are bidirectional sections; a switch at each interval end; one
    single-track run per interval, its sections exactly the interval's."""
    nodes = corridor_layout(EXAMPLE)[0]
    chainage = {n.node_id: n.chainage_m for n in nodes}
    bidi = [s for s in graph.sections if s.bidirectional]
    assert {s.id.removeprefix("-") for s in bidi} == set(
        plain_xml_texts(EXAMPLE)[0]["bidi"].split()
    )
    switches = sorted(chainage[j.id] for j in graph.junctions if j.kind is JunctionKind.SWITCH)
    assert switches == [c for interval in INTERVALS_M for c in interval]
    runs = single_track_runs(graph)
    assert len(runs) == len(INTERVALS_M)
    assert {s for run in runs for s in run} == {s.id for s in bidi}


def test_a_line_without_signals_builds_its_single_track_too(tmp_path: Path) -> None:
    """Moving block (no signals): the interval ends are priority switch nodes, still two runs."""
    spec = dataclasses.replace(EXAMPLE, block_length_m=None)
    assert shared_signals_m(spec) == ()
    net = build_network(spec, tmp_path)
    assert not track_database(net, "down").signal_positions_m
    assert len(single_track_runs(track_graph(net.net_file, net.additional_file))) == 2
