"""The LRT corridor network: generated plain XML, cached netconvert builds, track databases.

Golden numbers are the dissertation's LRT example (Thurston §4.2: 15 miles, a station each mile;
§3.2 / Appendix C: 50 mph MAS = 22.352 m/s). Route positions count SUMO's 0.1 m internal junction
lanes, so station spacing is compared within 0.5 m.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from itertools import pairwise
from pathlib import Path

import libsumo
import pytest
import sumolib
from hypothesis import given
from hypothesis import strategies as st

from capacity.track import Station, TrackDatabase
from networks import build as build_module
from networks.build import (
    BuiltNetwork,
    build_network,
    cache_key,
    default_cache_dir,
    default_corridor,
)
from networks.lrt import CorridorSpec, write_plain_xml
from networks.trackdb import track_database

MILE_M = 1609.344  # station spacing, §4.2
MAS_MPS = 22.352  # 50 mph, §3.2
SPACING_TOL_M = 0.5  # a 0.1 m internal lane per junction
ODOMETER_TOL_M = 0.01  # measured agreement: ~1e-11 m
QUARTER_MILE_BLOCKS = dataclasses.replace(default_corridor(), block_length_m=MILE_M / 4)
# 1 % up from Station 1 to Station 2, level beyond (chainage, elevation)
GRADED_SIGNALLED = dataclasses.replace(
    QUARTER_MILE_BLOCKS, elevation_profile_m=((0.0, 0.0), (MILE_M, 0.01 * MILE_M))
)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("netcache")


@pytest.fixture(scope="module")
def built(cache_dir: Path) -> BuiltNetwork:
    return build_network(default_corridor(), cache_dir)


# --- track database (pure) ---------------------------------------------------------------------


def _tiny_db(**changes: object) -> TrackDatabase:
    fields: dict[str, object] = dict(
        direction="up",
        edges=("a", "b"),
        edge_start_m=(0.0, 100.1),
        length_m=300.1,
        speed_starts_m=(0.0, 150.0, 200.0),
        speed_limits_mps=(20.0, 10.0, 15.0),
        grade_starts_m=(0.0, 120.0),
        grades_pct=(0.0, -1.5),
        stations=(Station("s1", "Station 1", 90.0, 40.0), Station("s2", "Station 2", 290.0, 240.0)),
        internal_edges=(":j_0",),
        internal_start_m=(100.0,),
    )
    fields.update(changes)
    return TrackDatabase(**fields)  # type: ignore[arg-type]


def test_track_database_lookups() -> None:
    """Positions, sections and stations are looked up by route position."""
    db = _tiny_db()
    assert db.route_position_m("b", 5.0) == pytest.approx(105.1)
    assert db.route_position_m(":j_0", 0.05) == pytest.approx(100.05)
    assert db.speed_limit_mps(149.9) == 20.0
    assert db.speed_limit_mps(150.0) == 10.0
    assert db.speed_limit_mps(1e6) == 15.0
    assert db.grade_pct(130.0) == -1.5
    assert db.speed_limit_changes_after(150.0) == ((200.0, 15.0),)
    assert [s.station_id for s in db.stations_after(90.0)] == ["s1", "s2"]
    assert [s.station_id for s in db.stations_after(90.1)] == ["s2"]
    with pytest.raises(KeyError):
        db.route_position_m("elsewhere", 0.0)


@pytest.mark.parametrize(
    "changes",
    [
        {"edge_start_m": (0.0,)},
        {"edge_start_m": (5.0, 100.1)},
        {"speed_limits_mps": (20.0, 0.0, 15.0)},
        {"speed_starts_m": (0.0, 200.0, 150.0)},
        {"grades_pct": (0.0,)},
        {"stations": (Station("s2", "Station 2", 290.0, 240.0), Station("s1", "S1", 90.0, 40.0))},
        {"internal_edges": ("j_0",)},
        {"length_m": 50.0},
    ],
)
def test_track_database_rejects_inconsistent_data(changes: dict[str, object]) -> None:
    """Unsorted, mismatched or non-positive data raise ValueError."""
    with pytest.raises(ValueError):
        _tiny_db(**changes)


def test_station_rejects_platform_beyond_stop() -> None:
    with pytest.raises(ValueError):
        Station("s", "S", stop_pos_m=10.0, platform_start_m=20.0)


@given(st.floats(min_value=-100.0, max_value=400.0))
def test_stations_after_splits_the_list(pos_m: float) -> None:
    """stations_after gives exactly the stations at or ahead of the position, in order."""
    db = _tiny_db()
    ahead = db.stations_after(pos_m)
    assert all(s.stop_pos_m >= pos_m for s in ahead)
    assert all(s.stop_pos_m < pos_m for s in db.stations[: len(db.stations) - len(ahead)])


# --- corridor spec and plain XML -------------------------------------------------------------


def test_default_corridor_is_the_lrt_example() -> None:
    """15 miles, 16 stations a mile apart, MAS 50 mph, no signals (§4.2, §3.2)."""
    spec = default_corridor()
    assert spec.line_length_m == pytest.approx(15 * MILE_M, abs=1e-9)
    assert (spec.n_stations, spec.station_spacing_m, spec.mas_mps) == (16, MILE_M, MAS_MPS)
    assert spec.block_length_m is None


@pytest.mark.parametrize(
    "changes",
    [
        {"line_length_m": 24000.0},
        {"block_length_m": 100.0},
        {"name": "a b"},
        {"mas_mps": 0.0},
        {"elevation_profile_m": ((10.0, 0.0), (5.0, 1.0))},
    ],
)
def test_corridor_spec_rejects_bad_values(changes: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        dataclasses.replace(default_corridor(), **changes)  # type: ignore[arg-type]


def test_plain_xml_has_a_train_stop_per_station_and_direction(tmp_path: Path) -> None:
    """32 trainStops named "Station N", each a 250 m platform ending at the edge end."""
    plain = write_plain_xml(default_corridor(), tmp_path)
    stops = ET.parse(plain.add_file).getroot().findall("trainStop")
    assert len(stops) == 32
    assert {s.get("name") for s in stops} == {f"Station {n}" for n in range(1, 17)}
    for s in stops:
        assert float(s.get("endPos", "0")) - float(s.get("startPos", "0")) == pytest.approx(250.0)
    nodes = ET.parse(plain.nod_file).getroot().findall("node")
    assert all(n.get("z") == "0" for n in nodes)
    assert {n.get("type") for n in nodes} == {"priority", "dead_end"}
    assert plain.routes["up"][0] == "up_00" and plain.routes["up"][-1] == "up_exit"
    assert len(plain.routes["down"]) == 17


# --- build and cache -----------------------------------------------------------------------------


def test_rebuild_reuses_the_cached_net(built: BuiltNetwork, cache_dir: Path) -> None:
    """A second build of the same spec does not rerun netconvert."""
    mtime_ns = built.net_file.stat().st_mtime_ns
    again = build_network(default_corridor(), cache_dir)
    assert again.cache_hit
    assert again.net_file == built.net_file
    assert again.net_file.stat().st_mtime_ns == mtime_ns


def test_changing_the_spec_changes_the_cache_key(cache_dir: Path) -> None:
    spec = default_corridor()
    assert cache_key(spec) == cache_key(default_corridor())
    assert cache_key(spec) != cache_key(dataclasses.replace(spec, mas_mps=20.0))
    assert cache_key(spec) != cache_key(QUARTER_MILE_BLOCKS)


def test_cache_dir_comes_from_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("CAPACITY_CACHE_DIR", str(tmp_path))
    assert default_cache_dir() == tmp_path
    monkeypatch.delenv("CAPACITY_CACHE_DIR")
    assert default_cache_dir() == Path(build_module.__file__).resolve().parent / "build"


def test_netconvert_failure_raises_with_its_stderr(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A bad option fails loudly and leaves no net file behind."""
    options = (*build_module.NETCONVERT_OPTIONS, "--no-such-option", "1")
    monkeypatch.setattr(build_module, "NETCONVERT_OPTIONS", options)
    with pytest.raises(RuntimeError, match="no-such-option"):
        build_network(default_corridor(), tmp_path)
    assert not list(tmp_path.glob("*/*.net.xml")) and not list(tmp_path.glob("*/.*"))


# --- track database from the built network ---------------------------------------------------


@pytest.mark.parametrize("direction", ["up", "down"])
def test_stations_are_a_mile_apart(built: BuiltNetwork, direction: str) -> None:
    """16 stations per direction, 1609.344 m apart in route position, the first after entry."""
    db = track_database(built, direction)
    assert len(db.stations) == 16
    stops = [s.stop_pos_m for s in db.stations]
    assert stops[0] == pytest.approx(400.0, abs=SPACING_TOL_M)
    for a, b in pairwise(stops):
        assert b - a == pytest.approx(MILE_M, abs=SPACING_TOL_M)
    assert all(s.platform_length_m == pytest.approx(250.0) for s in db.stations)
    numbers = list(range(1, 17)) if direction == "up" else list(range(16, 0, -1))
    assert [s.name for s in db.stations] == [f"Station {n}" for n in numbers]


@pytest.mark.parametrize("direction", ["up", "down"])
def test_speed_limit_is_the_mas_everywhere_and_track_is_flat(
    built: BuiltNetwork, direction: str
) -> None:
    db = track_database(built, direction)
    assert db.speed_limits_mps == pytest.approx((MAS_MPS,), abs=1e-9)
    assert db.speed_limit_changes_after(0.0) == ()
    assert all(db.speed_limit_mps(x) == pytest.approx(MAS_MPS) for x in range(0, 27100, 50))
    assert db.grades_pct == (0.0,)


def test_internal_lanes_count_in_route_positions(built: BuiltNetwork) -> None:
    """Each junction adds a 0.1 m internal lane between an edge's end and the next edge."""
    db = track_database(built, "up")
    assert len(db.internal_edges) == len(db.edges) - 1 == 16
    gaps = [b - a for a, b in zip(db.internal_start_m, db.edge_start_m[1:], strict=True)]
    assert gaps == pytest.approx([0.1] * 16, abs=1e-6)
    expected_m = 400.0 + 15 * MILE_M + 2500.0 + 16 * 0.1
    assert db.length_m == pytest.approx(expected_m, abs=1e-6)


def test_signalled_variant_has_rail_signals_every_block(cache_dir: Path) -> None:
    """Quarter-mile blocks: 16 station signals + 3 per interstation + 5 on the exit track."""
    net = build_network(QUARTER_MILE_BLOCKS, cache_dir)
    sumo_net = sumolib.net.readNet(str(net.net_file))
    signals = [n for n in sumo_net.getNodes() if n.getType() == "rail_signal"]
    assert len(signals) == 2 * (16 + 15 * 3 + 5)
    db = track_database(net, "down")
    stops = [s.stop_pos_m for s in db.stations]
    assert [b - a for a, b in pairwise(stops)] == pytest.approx([MILE_M] * 15, abs=SPACING_TOL_M)


def test_grades_come_from_node_elevation(cache_dir: Path) -> None:
    """1 % up between Stations 1 and 2 is +1 % on "up" and -1 % on "down"."""
    net = build_network(GRADED_SIGNALLED, cache_dir)
    up, down = track_database(net, "up"), track_database(net, "down")
    midway_up = up.stations[0].stop_pos_m + MILE_M / 2
    midway_down = down.stations[-1].stop_pos_m - MILE_M / 2
    assert up.grade_pct(midway_up) == pytest.approx(1.0, abs=1e-6)
    assert down.grade_pct(midway_down) == pytest.approx(-1.0, abs=1e-6)
    assert up.grade_pct(up.stations[5].stop_pos_m) == pytest.approx(0.0, abs=1e-9)


# --- integration with real libsumo -----------------------------------------------------------

TRAIN_LENGTH_M = 243.84  # 800 ft, Appendix C
FORCED_SPEED_MPS = 20.0
# One 1 s step at 20 m/s puts the front 0.05 m onto the junction at Station 1 (route 400.0-400.1).
DEPART_POS_M = 400.0 - FORCED_SPEED_MPS + 0.05


def _write_vtype(tmp_path: Path) -> Path:
    path = tmp_path / "train.rou.xml"
    path.write_text(
        f'<routes><vType id="t" vClass="rail" length="{TRAIN_LENGTH_M}" accel="1.0" '
        'decel="1.0" maxSpeed="30"/></routes>\n',
        encoding="utf-8",
    )
    return path


def _run_and_compare(net: BuiltNetwork, dbs: dict[str, TrackDatabase]) -> dict[str, set[str]]:
    """Drive one train per direction at a forced speed; compare positions every step."""
    roads: dict[str, set[str]] = {d: set() for d in dbs}
    for d, edges in net.routes.items():
        libsumo.route.add(f"r_{d}", list(edges))
        libsumo.vehicle.add(
            f"v_{d}", f"r_{d}", typeID="t", depart="0", departPos=str(DEPART_POS_M), departSpeed="0"
        )
    libsumo.simulationStep()
    for d in dbs:
        libsumo.vehicle.setSpeedMode(f"v_{d}", 0)
        libsumo.vehicle.setSpeed(f"v_{d}", FORCED_SPEED_MPS)
    while libsumo.simulation.getMinExpectedNumber() > 0:
        present = set(libsumo.vehicle.getIDList())
        for d, db in dbs.items():
            if (v := f"v_{d}") in present:
                road = libsumo.vehicle.getRoadID(v)
                pos_m = db.route_position_m(road, libsumo.vehicle.getLanePosition(v))
                assert pos_m == pytest.approx(
                    DEPART_POS_M + libsumo.vehicle.getDistance(v), abs=ODOMETER_TOL_M
                ), (d, road)
                roads[d].add(road)
        libsumo.simulationStep()
    return roads


@pytest.mark.integration
@pytest.mark.parametrize("spec", [default_corridor(), GRADED_SIGNALLED], ids=["plain", "signals"])
def test_route_position_matches_sumo_odometer(
    spec: CorridorSpec, cache_dir: Path, tmp_path: Path
) -> None:
    """route_position_m(road, lane pos) == departPos + getDistance over both whole routes."""
    net = build_network(spec, cache_dir)
    dbs = {d: track_database(net, d) for d in net.routes}
    libsumo.start(
        [
            sumolib.checkBinary("sumo"),
            "-n",
            str(net.net_file),
            "-a",
            str(net.additional_file),
            "-r",
            str(_write_vtype(tmp_path)),
            "--no-step-log",
            "true",
            "--railsignal.default-classes",
            "",
            "--time-to-teleport",
            "-1",
            "--step-length",
            "1",
        ]
    )
    try:
        roads = _run_and_compare(net, dbs)
    finally:
        libsumo.close()
    for d, edges in net.routes.items():
        assert set(edges) <= roads[d], f"{d}: the train did not cover its route"
        assert any(r.startswith(":") for r in roads[d]), f"{d}: never seen on a junction"
