"""A branch joining the generated line's trunk at a flat junction or a flyover, built and read back.

The example line is 4000 m of trunk with three stations (0, 2000, 4000 m), a 500 m exit track
and 700 m blocks; the branch joins at 1000 m with stations 600 m and 1500 m along it. Flat, the
branch's down track crosses the trunk's up track on a diamond 48.8 m before the junction
(``networks.branch_rules.diamond_m``); a flyover crosses it with no node. Each layout is built
with netconvert once (module fixtures, ~0.1 s each); none runs SUMO.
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
from lrt_corridors import xml_digest

from capacity.model.track import TrackDatabase
from capacity.model.track_graph import JunctionKind, Movement, TrackGraph
from capacity.run.plans import corridor_of
from capacity.study.schema import Study
from capacity_cli import main
from networks.branch_rules import (
    JUNCTION_SIGNAL_M,
    BranchSpec,
    branch_of,
    branch_zone_m,
    diamond_m,
)
from networks.build import BuiltNetwork, build_network, cache_key
from networks.lrt import CorridorSpec, corridor_layout, plain_xml_texts
from networks.track_graph import track_graph
from networks.trackdb import track_database

ROUTES: Final = ("up", "down", "branch_up", "branch_down")
JUNCTION_M: Final = 1000.0
BRANCH_STATIONS_M: Final = (600.0, 1500.0)
LINE: Final = CorridorSpec(
    name="branch", line_length_m=4000.0, n_stations=3, station_spacing_m=2000.0,
    exit_track_m=500.0, block_length_m=700.0,
    branch=BranchSpec(JUNCTION_M, BRANCH_STATIONS_M, "flat"),
)  # fmt: skip
FLYOVER: Final = dataclasses.replace(
    LINE, name="flyover", branch=BranchSpec(JUNCTION_M, BRANCH_STATIONS_M, "flyover")
)
BACK_M, DIAMOND_M = diamond_m(LINE.track_spacing_m)  # 48.826 m of trunk, 49.044 m of branch
JUNCTION_LANE_M: Final = 0.1  # SUMO's internal lane at a junction (minimal junction shapes)
LENGTH_TOL_M: Final = 1e-5
#: Lines without a branch whose outputs must not change: (plain XML + routes, repr, cache key)
#: digests from the generator before ``branch`` existed (HEAD 0d80f22, SUMO 1.28.0).
UNCHANGED: Final = {
    "default": (CorridorSpec(), ("6343d2a7a79792f2", "3d5635e5b15ee4c1", "b7487f5014d5d33f")),
    "blocks": (
        CorridorSpec(block_length_m=1077.1885),
        ("7169602197ba1e33", "8f8e21b595cfd3b0", "11cd5b6ad9d3d215"),
    ),
    "single": (
        CorridorSpec(name="single", single_track_m=((2000.0, 5000.0), (7000.0, 12000.0)),
                     block_length_m=1000.0),
        ("2e2898ddd7387307", "8bdae1db675d53a9", "873699f137ecabb7"),
    ),
}  # fmt: skip


# --- before netconvert ------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(UNCHANGED))
def test_lines_without_a_branch_are_unchanged(name: str) -> None:
    """No branch: the plain XML, routes, repr and cache key are the ones from before."""
    spec, before = UNCHANGED[name]
    repr_digest = hashlib.sha256(repr(spec).encode()).hexdigest()[:16]
    assert (xml_digest(spec), repr_digest, cache_key(spec)) == before
    assert set(plain_xml_texts(spec)[1]) == {"up", "down"}


@pytest.mark.parametrize("spec", [LINE, FLYOVER], ids=["flat", "flyover"])
def test_the_four_routes_are_connected_and_share_the_trunk(spec: CorridorSpec) -> None:
    """Each route's edges follow on node to node; branch_up joins up at the junction switch and
    runs on to up's end, branch_down runs down's edges to the switch, then the branch."""
    _, edges, routes = corridor_layout(spec)
    by_id = {e.edge_id: e for e in edges}
    assert tuple(routes) == ROUTES
    for edge_ids in routes.values():
        assert all(by_id[a].to_node == by_id[b].from_node for a, b in pairwise(edge_ids))
    up, down, branch_up, branch_down = (routes[r] for r in ROUTES)
    merge = next(i for i, e in enumerate(branch_up) if e.startswith("up_"))
    assert branch_up[merge:] == up[up.index(branch_up[merge]) :]
    assert by_id[branch_up[merge]].from_node == by_id[branch_up[merge - 1]].to_node
    diverge = next(i for i, e in enumerate(branch_down) if e.startswith("branch_"))
    assert branch_down[:diverge] == down[:diverge]
    assert not set(branch_up[:merge]) & set(up) and not set(branch_down[diverge:]) & set(down)


def test_branch_stations_have_a_stop_per_track_and_share_the_trunk_ones() -> None:
    """Branch station k: branch_up_st0k and branch_down_st0k, a platform each ending at its
    node; the trunk's stops beyond the junction are on the branch routes' edges too."""
    texts, routes = plain_xml_texts(LINE)
    stops = {s.get("id"): s for s in ET.fromstring(texts["add"]).findall("trainStop")}
    assert len(stops) == 2 * (LINE.n_stations + len(BRANCH_STATIONS_M))
    for k in (1, 2):
        for track in ("branch_up", "branch_down"):
            stop = stops[f"{track}_st{k:02d}"]
            assert stop.get("name") == f"Branch station {k}"
            assert stop.get("lane", "").removesuffix("_0") in routes[track]
    on_route = {r: {s for s, e in stops.items() if e.get("lane", "")[:-2] in routes[r]}
                for r in ROUTES}  # fmt: skip
    assert (
        on_route["branch_up"] >= {"up_st02", "up_st03"} and "up_st01" not in on_route["branch_up"]
    )
    assert on_route["branch_down"] >= {"down_st03", "down_st02"}
    assert "down_st01" not in on_route["branch_down"]


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"branch": BranchSpec(1800.0, (600.0,))}, r"^branch_junction_m: .* between two stations"),
        ({"branch": BranchSpec(5000.0, (600.0,))}, r"^branch_junction_m: .* between two stations"),
        ({"curves": ((900.0, 1200.0, 500.0),)}, r"^branch_junction_m: .* straight track"),
        ({"gradients": ((300.0, 960.0, 1.0),)}, r"^branch_junction_m: .* must be level"),
        ({"single_track_m": ((1100.0, 1500.0),)}, r"^branch_junction_m: .* double track"),
        ({"branch": BranchSpec(1000.0, (300.0,))}, r"^branch_station_positions_m: the first"),
        ({"branch": BranchSpec(1000.0, (600.0, 800.0))}, r"^branch_station_positions_m: .* apart"),
    ],
)
def test_an_impossible_branch_is_refused_naming_the_key(
    change: dict[str, object], match: str
) -> None:
    """Junction on a platform or off the line, on a curve, a gradient or near single track;
    branch stations too near the junction or each other: one line naming the study key."""
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(LINE, **change)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((1000.0, (), "flat"), r"^branch_station_positions_m: the branch needs a station"),
        ((1000.0, (900.0, 700.0), "flat"), r"^branch_station_positions_m: .* strictly increasing"),
        ((1000.0, ("far",), "flat"), r"^branch_station_positions_m: must be a list of numbers"),
        ((math.nan, (700.0,), "flat"), r"^branch_junction_m: must be finite"),
        ((1000.0, (700.0,), "grade-separated"), r'^branch_junction: must be "flat" or "flyover"'),
    ],
)
def test_bad_branch_values_are_refused(args: tuple[object, object, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        BranchSpec(*args)  # type: ignore[arg-type]


def test_the_study_file_keys_reach_the_corridor() -> None:
    """[network] branch_junction_m, branch_station_positions_m (units), branch_junction."""
    schemes = [{"type": "moving-block-worst-case"}]
    network = {"branch_junction_m": "5.6 km", "branch_station_positions_m": [1200, "2.8 km"],
               "branch_junction": "flyover"}  # fmt: skip
    study = Study.model_validate({"network": network, "schemes": schemes})
    assert corridor_of(study).branch == BranchSpec(5600.0, (1200.0, 2800.0), "flyover")
    assert corridor_of(Study.model_validate({"schemes": schemes})).branch is None
    assert branch_of(5600.0, (1200.0,), None) == BranchSpec(5600.0, (1200.0,), "flat")
    with pytest.raises(ValueError, match=r"^branch_junction_m: a branch needs its junction"):
        branch_of(None, (1200.0,), None)


def test_a_bad_branch_is_reported_at_the_network_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """validate: a junction on a platform blames [network] and names the key."""
    study = tmp_path / "study.toml"
    study.write_text('[network]\nbranch_junction_m = 4900\nbranch_station_positions_m = [600]\n'
                     '[[schemes]]\ntype = "moving-block-worst-case"\n')  # fmt: skip
    assert main(["validate", str(study)]) == 2
    assert "network: branch_junction_m: the junction" in capsys.readouterr().err


# --- the built networks -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def flat(tmp_path_factory: pytest.TempPathFactory) -> BuiltNetwork:
    return build_network(LINE, tmp_path_factory.mktemp("netcache"))


@pytest.fixture(scope="module")
def flyover(tmp_path_factory: pytest.TempPathFactory) -> BuiltNetwork:
    return build_network(FLYOVER, tmp_path_factory.mktemp("netcache"))


def _graph(net: BuiltNetwork) -> TrackGraph:
    return track_graph(net.net_file, net.additional_file)


def _route_movements(graph: TrackGraph, net: BuiltNetwork, route: str) -> list[Movement]:
    edges = net.routes[route]
    return [graph.movement(a, b) for a, b in pairwise(edges)]


def _junction_kinds(graph: TrackGraph) -> dict[JunctionKind, int]:
    kinds = [j.kind for j in graph.junctions if j.kind in (JunctionKind.SWITCH,
                                                           JunctionKind.CROSSING)]  # fmt: skip
    return {k: kinds.count(k) for k in set(kinds)}


def test_the_flat_junction_crosses_up_on_a_diamond(flat: BuiltNetwork) -> None:
    """Flat: one CROSSING (the diamond), whose movements are SUMO foes: branch_down's conflicts
    with up's (and branch_up's) over it and with nothing else there; two switches."""
    graph = _graph(flat)
    assert _junction_kinds(graph) == {JunctionKind.SWITCH: 2, JunctionKind.CROSSING: 1}
    diamond = next(j for j in graph.junctions if j.kind is JunctionKind.CROSSING)
    up = set(_route_movements(graph, flat, "up")) & set(diamond.movements)
    down = set(_route_movements(graph, flat, "branch_down")) & set(diamond.movements)
    assert len(up) == len(down) == 1
    assert set(graph.conflicting(down.pop())) == up
    assert set(_route_movements(graph, flat, "branch_up")).isdisjoint(diamond.movements)


def test_the_flyover_has_no_conflict_with_up(flyover: BuiltNetwork) -> None:
    """Flyover: no crossing, and no movement of branch_down conflicts with any of up's."""
    graph = _graph(flyover)
    assert _junction_kinds(graph) == {JunctionKind.SWITCH: 2}
    up = set(_route_movements(graph, flyover, "up"))
    for m in _route_movements(graph, flyover, "branch_down"):
        assert up.isdisjoint(graph.conflicting(m))


@pytest.mark.parametrize("net_name", ["flat", "flyover"])
def test_the_merge_and_the_diverge_are_switches(
    net_name: str, request: pytest.FixtureRequest
) -> None:
    """branch_up's movement onto the up track conflicts with up's into the same section;
    branch_down's off the down track with down's out of it."""
    net: BuiltNetwork = request.getfixturevalue(net_name)
    graph = _graph(net)
    moves = {r: set(_route_movements(graph, net, r)) for r in ROUTES}
    for joining, trunk in (("branch_up", "up"), ("branch_down", "down")):
        own = moves[joining] - moves[trunk]
        switch = [m for m in own if set(graph.conflicting(m)) & moves[trunk]]
        assert len(switch) == 1, joining


@pytest.fixture(scope="module")
def dbs(flat: BuiltNetwork) -> dict[str, TrackDatabase]:
    return {r: track_database(flat, r) for r in ROUTES}


def test_track_databases_of_the_four_routes(dbs: dict[str, TrackDatabase]) -> None:
    """Stations in running order; lengths are chainage (trunk and branch) plus the junction
    lanes SUMO counts (0.1 m each, more at the diamond)."""
    assert [s.station_id for s in dbs["branch_up"].stations] == [
        "branch_up_st02",
        "branch_up_st01",
        "up_st02",
        "up_st03",
    ]
    assert [s.station_id for s in dbs["branch_down"].stations] == [
        "down_st03",
        "down_st02",
        "branch_down_st01",
        "branch_down_st02",
    ]
    branch_m = BRANCH_STATIONS_M[-1]
    chainage_m = {
        "up": 400.0 + 4000.0 + 500.0,
        "down": 400.0 + 4000.0 + 500.0,
        "branch_up": 400.0 + branch_m + (4000.0 - JUNCTION_M) + 500.0,
        "branch_down": 400.0 + (4000.0 - JUNCTION_M) + branch_m + 500.0,
    }
    for r, db in dbs.items():
        lanes_m = db.length_m - chainage_m[r]
        assert lanes_m == pytest.approx(JUNCTION_LANE_M * len(db.internal_edges), abs=0.2), r
    first = dbs["branch_down"].stations[2]
    passed = sum(s < first.stop_pos_m for s in dbs["branch_down"].internal_start_m)
    assert first.stop_pos_m == pytest.approx(
        400.0 + 3000.0 + BRANCH_STATIONS_M[0] + JUNCTION_LANE_M * passed, abs=0.2
    )


def test_a_signal_protects_each_approach(flat: BuiltNetwork, dbs: dict[str, TrackDatabase]) -> None:
    """Up: a signal 20 m before the diamond; down and branch_down: 20 m before the diverging
    switch; branch_up: 20 m before its clearance with the up track; no other signal within
    50 m of them. A flyover has the same signals."""
    diamond_m_ = JUNCTION_M - BACK_M
    expected_m = {
        "up": 400.0 + diamond_m_ - JUNCTION_SIGNAL_M,
        "down": 400.0 + (4000.0 - JUNCTION_M) - JUNCTION_SIGNAL_M,
        "branch_down": 400.0 + (4000.0 - JUNCTION_M) - JUNCTION_SIGNAL_M,
        "branch_up": 400.0 + BRANCH_STATIONS_M[-1] - branch_zone_m(LINE.track_spacing_m),
    }
    for r, at_m in expected_m.items():
        signals_m = dbs[r].signal_positions_m
        near = [s for s in signals_m if abs(s - at_m) < 50.0]
        assert len(near) == 1 and near[0] == pytest.approx(at_m, abs=1.0), r
    flyover_nodes = corridor_layout(FLYOVER)[0]
    flat_nodes = corridor_layout(LINE)[0]
    signal_ids = [{n.node_id for n in nodes if n.node_type == "rail_signal"}
                  for nodes in (flat_nodes, flyover_nodes)]  # fmt: skip
    assert signal_ids[0] == signal_ids[1]
