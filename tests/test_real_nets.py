"""Real OSM-derived nets (tests/data/nets) as user networks, both directions of one line each.

Each net's line.toml names a line of its ptlines.xml and nothing else: the directions are derived
by networks.ptline_lines (networks.ptlines' rules); these tests check the rules on the nets that
need them (a route broken as the import wrote it, a ring, a stop off the route, a stop on a loop
track, a line the import left one-way), and that both directions' track databases derive. The
nets have no junction-internal lanes, so route lengths are sums of edge lengths (netconvert's
2-decimal lengths).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import pytest
import sumolib

from capacity.model.stock import emu
from capacity_cli import main
from networks.build import BuiltNetwork
from networks.ptlines import Stop, ptline_route, read_ptlines, read_stops, reversed_line
from networks.trackdb import track_database
from networks.user import load_user_line, user_network
from traci_control.routes import vtype_xml, write_route_file

NETS = Path(__file__).resolve().parent / "data" / "nets"
NAMES = ["RE70", "brockenbahn", "jena_tram", "s42_ring"]


@cache
def _sumo(name: str) -> tuple[Any, dict[str, Stop]]:
    net = sumolib.net.readNet(str(NETS / name / "net.net.xml"))
    return net, read_stops(net, NETS / name / "stops.add.xml")


@cache
def _network(name: str) -> BuiltNetwork:
    return user_network(load_user_line(NETS / name), check=False)


def _ptline(name: str, ptline_id: str) -> Any:
    return next(p for p in read_ptlines(NETS / name / "ptlines.xml") if p.ptline_id == ptline_id)


def test_a_break_keeps_the_longest_drivable_part_and_a_detour_reaches_a_loop_stop() -> None:
    """Brockenbahn: nothing connects 10513470#1 on, so the line starts after the break (its two
    Drei Annen Hohne stops are skipped); Schierke is reached over the loop track the ptLine's
    stop is on, off the main track the written route takes."""
    net, stops = _sumo("brockenbahn")
    line = ptline_route(net, stops, _ptline("brockenbahn", "54455"))
    assert line.route[0] == "174355386" and "10513470#1" not in line.route
    assert line.skipped == ("255683795", "3326686675")
    assert line.stops == ("255683717",)
    assert "434344039#0" in line.route and "-1238028805#3" not in line.route
    assert line.length_m == pytest.approx(5469.99, abs=0.01)


def test_a_first_stop_behind_the_route_extends_it_back_with_room_for_a_train() -> None:
    """Jena line 3 outbound: its Winzerla stop is on the edge before the written route, which
    grows back to it and one edge more for 150 m of entry track (27.89 m + 152.54 m)."""
    net, stops = _sumo("jena_tram")
    line = ptline_route(net, stops, _ptline("jena_tram", "3474899"), entry_m=150.0)
    assert line.route[:3] == ("194083387", "1350384122", "239203102")
    assert [stops[s].name for s in line.stops] == ["Winzerla", "Freizeitbad"]
    assert line.skipped == ()


def test_a_ring_is_one_lap_cut_between_its_last_stop_and_its_first() -> None:
    """S42: the ptLine's 271 edges repeat the first; the lap is the 270 others, once each,
    cut in the 1.6 km between Schönhauser Allee and Gesundbrunnen; the way back is the same
    edges' bidi partners with the stations in reverse order."""
    net, stops = _sumo("s42_ring")
    ptline = _ptline("s42_ring", "14983")
    up = ptline_route(net, stops, ptline)
    assert set(up.route) == set(ptline.route) and len(up.route) == 270
    assert up.length_m == pytest.approx(37000.22, abs=0.01)
    names = [stops[s].name for s in up.stops]
    assert (names[0], names[-1], len(names)) == ("Gesundbrunnen", "Schönhauser Allee", 27)
    down = reversed_line(net, stops, up, "rail_urban")
    assert {net.getEdge(e).getBidi().getID() for e in down.route} == set(up.route)
    assert [stops[s].name for s in down.stops] == names[::-1]


def test_a_line_left_one_way_runs_back_over_its_track_both_ways() -> None:
    """Brockenbahn: of line HSB's two ptLines the Harzquerbahn keeps no stop in the cut-out and
    the Brockenbahn runs one way only up to Schierke; down runs back from the end of up's track
    both ways (-1238028805#0/#1 reversed) to Schierke's main-track platform, and the notes say
    all of it."""
    line = load_user_line(NETS / "brockenbahn")
    down = next(d for d in line.directions if d.name == "down")
    assert down.route == ("1238028805#0", "1238028805#1", "1238028805#2", "1238028805#3")
    assert down.stops == ("1422731752",)
    assert len(line.notes) == 3 and "4557453 (Harzquerbahn) left out" in line.notes[0]
    assert "346 m back from up's track both ways to Schierke" in line.notes[2]


def test_a_named_line_that_is_not_in_the_ptlines_is_refused(tmp_path: Path) -> None:
    """``lines = ["S5"]`` on RE70's folder names the line and the lines the file has."""
    for f in ("net.net.xml", "stops.add.xml", "ptlines.xml"):
        (tmp_path / f).write_bytes((NETS / "RE70" / f).read_bytes())
    (tmp_path / "line.toml").write_text(
        'net_file = "net.net.xml"\nadditional_file = "stops.add.xml"\nlines = ["S5"]\n',
        encoding="utf-8")
    with pytest.raises(ValueError, match=r"line.toml: lines: 'S5' is not a line of "
                                         r"ptlines.xml: it has RE 70"):
        load_user_line(tmp_path)


# (stations, route length m, first stop m) per direction; lengths are the edge sums of line.toml
GOLDEN = {
    ("RE70", "up"): (["Oberstaufen"], 1403.26, 971.57 + 151.43),
    ("RE70", "down"): (["Oberstaufen"], 987.99, 184.03 + 151.07),
    ("brockenbahn", "up"): (["Schierke"], 5469.99, 5469.99 - 153.12 - 5.98 - 29.39),
    ("brockenbahn", "down"): (["Schierke"], 345.59, 153.12 + 5.98 + 27.97 + 158.52),
    ("jena_tram", "up"): (["Freizeitbad", "Winzerla"], 1183.51, 115.85),
    ("jena_tram", "down"): (["Winzerla", "Freizeitbad"], 1142.78, 152.54 + 27.89),
}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("direction", ["up", "down"])
def test_both_directions_derive_their_track_databases(name: str, direction: str) -> None:
    """Each direction of each line: its stations in order, its length, curves of positive
    length (no junction lanes), and signals where the net has rail signals."""
    net = _network(name)
    db = track_database(net, direction)
    sumo_net, _ = _sumo(name)
    route_m = sum(sumo_net.getEdge(e).getLength() for e in net.routes[direction])
    assert db.length_m == pytest.approx(route_m, abs=1e-6)
    assert [s.station_id for s in db.stations] == list(net.stops[direction])
    assert all(c.end_m > c.start_m for c in db.curvature_sections)
    assert bool(db.signal_positions_m) == (name in ("brockenbahn", "s42_ring"))
    if (name, direction) in GOLDEN:
        stations, length_m, first_m = GOLDEN[(name, direction)]
        assert [s.name for s in db.stations] == stations
        assert db.length_m == pytest.approx(length_m, abs=0.01)
        assert db.stations[0].stop_pos_m == pytest.approx(first_m, abs=0.01)


@pytest.mark.parametrize(("name", "vclass"), [("RE70", "rail"), ("brockenbahn", "rail"),
                                              ("jena_tram", "tram"), ("s42_ring", "rail_urban")])
def test_the_trains_take_a_vehicle_class_the_route_lanes_allow(
        name: str, vclass: str, tmp_path: Path) -> None:
    """The tram lanes allow only tram, the S-Bahn ring's only rail_urban: the network carries
    the class, and the route file's vTypes are of it (SUMO refuses a train on lanes barring
    its class)."""
    net = _network(name)
    assert net.vclass == vclass
    assert f'vClass="{vclass}"' in vtype_xml(emu(), 20.0, vclass=net.vclass)
    routes = write_route_file(tmp_path / "r.rou.xml", [emu(), emu(60.0)], 20.0, net.routes,
                              vclass=net.vclass)
    assert routes.read_text(encoding="utf-8").count(f'vClass="{vclass}"') == 2


@pytest.mark.parametrize("name", [
    *NAMES[:-1], pytest.param(NAMES[-1], marks=pytest.mark.integration),  # s42: ~1 s
])
def test_the_study_on_each_net_validates(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    """``capacity validate tests/data/nets/<name>/study.toml`` passes (exit 0, "ok") and says
    what deriving the line from its ptLines guessed."""
    assert main(["validate", str(NETS / name / "study.toml")]) == 0
    out, err = capsys.readouterr()
    assert ": ok, " in out
    notes = [ln for ln in err.splitlines() if ln.startswith("note: ")]
    assert len(notes) == len(load_user_line(NETS / name).notes)
    assert all(": network.folder: " in ln for ln in notes)
