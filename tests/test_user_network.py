"""User networks as they are: the shipped example folder, line descriptions, track databases.

``networks/example_user_line/`` was generated once by the corridor generator (its line.toml
gives the spec): 3 stations 1 km apart, 300 m entry and 400 m exit track, 40 km/h from chainage
300 m to 600 m, a 1 % rise on an 800 m radius curve from 1300 m to 1700 m. Route positions count
SUMO's 0.1 m junction lane at each of its 7 junctions per direction (3 stations, 4 section ends).
"""

from __future__ import annotations

import re
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest

from networks.trackdb import track_database
from networks.user import EXAMPLE_FOLDER, load_user_line, user_network

MAS_MPS = 22.352  # 50 mph, Thurston §3.2
JUNCTION_LANE_M = 0.1

EXAMPLE_ROUTE_M = 300.0 + 2000.0 + 400.0 + 7 * JUNCTION_LANE_M  # junctions: 3 stations, 4 ends


@pytest.mark.parametrize("direction", ["up", "down"])
def test_example_user_line_gives_its_track_database(direction: str) -> None:
    """The shipped user network: stations, length, 40 km/h section, grade, curve; no netconvert."""
    net = user_network(load_user_line(EXAMPLE_FOLDER))
    assert net.spec is None and net.net_file.parent == EXAMPLE_FOLDER
    db = track_database(net, direction)
    assert db.length_m == pytest.approx(EXAMPLE_ROUTE_M, abs=1e-6)
    numbers = [1, 2, 3] if direction == "up" else [3, 2, 1]
    assert [s.name for s in db.stations] == [f"Station {n}" for n in numbers]
    assert [s.stop_pos_m for s in db.stations] == pytest.approx([300.0, 1300.3, 2300.6], abs=1e-6)
    starts_m = (0.0, 600.1, 900.3) if direction == "up" else (0.0, 1700.4, 2000.6)
    assert db.speed_starts_m == pytest.approx(starts_m, abs=1e-6)
    assert db.speed_limits_mps == pytest.approx((MAS_MPS, 40.0 / 3.6, MAS_MPS), abs=1e-6)
    (curve,) = db.curvature_sections
    assert curve.radius_m == pytest.approx(800.0, rel=1e-6)
    mid_curve_m, grade_pct = (1800.5, 1.0) if direction == "up" else (800.2, -1.0)  # chainage 1500
    assert db.grade_pct(mid_curve_m) == pytest.approx(grade_pct, abs=0.01)
    assert db.curve_at(mid_curve_m) is curve


def test_user_line_carries_dwell_mas_and_a_content_digest(tmp_path: Path) -> None:
    """Dwells per stop, the stated MAS, and a digest that follows the files, from any folder."""
    line = load_user_line(EXAMPLE_FOLDER / "line.toml")
    net = user_network(line)
    assert [s.dwell_s for s in track_database(net, "up").stations] == [30.0, 20.0, 30.0]
    assert [s.dwell_s for s in track_database(net, "down").stations] == [None] * 3
    assert line.mas_mps == MAS_MPS
    copy = tmp_path / "copy"
    shutil.copytree(EXAMPLE_FOLDER, copy)
    assert load_user_line(copy).digest == line.digest
    add_file = copy / "example_user_line.add.xml"
    add_file.write_text(add_file.read_text().replace('name="Station 2"', 'name="Middle"'))
    assert load_user_line(copy).digest != line.digest


def _description(**changes: Any) -> dict[str, Any]:
    description = tomllib.loads((EXAMPLE_FOLDER / "line.toml").read_text(encoding="utf-8"))
    description.update(changes)
    return {k: v for k, v in description.items() if v is not None}


def _up(**changes: Any) -> dict[str, Any]:
    up = {
        "route": ["up_00", "up_01", "up_01b1", "up_01b2", "up_02", "up_02b1", "up_02b2", "up_exit"]
    }
    up.update(changes)
    return {"up": {k: v for k, v in up.items() if v is not None}}


@pytest.mark.parametrize(
    ("description", "message"),
    [
        (_description(colour="red"), "unknown keys ['colour']"),
        (_description(directions=None), "directions"),
        (_description(directions={}), "directions"),
        (_description(directions=_up(route=[])), "directions.up.route"),
        (_description(directions=_up(route=None)), "needs route"),
        (_description(directions=_up(platforms=[])), "unknown keys ['platforms']"),
        (_description(directions=_up(dwell_s=[30.0])), "dwell_s needs stops"),
        (_description(directions=_up(stops=["up_st01"], dwell_s=["long"])), "list of seconds"),
        (_description(net_file="missing.net.xml"), "net_file: no file"),
        (_description(mas_mps=-1.0), "mas_mps"),
        (_description(directions=_up(route=["up_00", "up_02"])), "no connection"),
        (_description(directions=_up(stops=["up_st01", "down_st02"])), "not on the route"),
        (_description(directions=_up(stops=["up_st02", "up_st01"])), "not in running order"),
        (_description(mas_mps=None, directions=_up(route=["nowhere"])), "not in the network"),
    ],
)
def test_user_line_rejects_bad_descriptions(description: dict[str, Any], message: str) -> None:
    """A bad line description or a route/stop the network lacks raises ValueError with the key."""
    with pytest.raises(ValueError, match=re.escape(message)):
        user_network(load_user_line(EXAMPLE_FOLDER, description))


def test_user_line_without_mas_takes_the_highest_route_speed() -> None:
    """Without mas_mps the line speed is the fastest lane on its routes."""
    line = load_user_line(EXAMPLE_FOLDER, _description(mas_mps=None))
    assert line.mas_mps == pytest.approx(MAS_MPS, abs=1e-6)


def test_a_route_through_a_lane_that_forbids_the_train_names_the_edge(tmp_path: Path) -> None:
    """Two edges built by netconvert, ``ab`` for rail only and ``bc`` for trams only: no rail
    class is allowed on the whole route, and the error names the edge that forbids the class
    the rest of the route allows."""
    import subprocess

    import sumolib

    (tmp_path / "n.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="500" y="0"/>'
        '<node id="c" x="1000" y="0"/></nodes>', encoding="utf-8")
    (tmp_path / "e.edg.xml").write_text(
        '<edges><edge id="ab" from="a" to="b" allow="rail" speed="20"/>'
        '<edge id="bc" from="b" to="c" allow="tram" speed="20"/></edges>', encoding="utf-8")
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(tmp_path / "n.nod.xml"),
                    "-e", str(tmp_path / "e.edg.xml"), "-o", str(tmp_path / "mixed.net.xml")],
                   check=True, capture_output=True)
    (tmp_path / "mixed.add.xml").write_text("<additional/>", encoding="utf-8")
    description = {"net_file": "mixed.net.xml", "additional_file": "mixed.add.xml",
                   "directions": {"up": {"route": ["ab", "bc"]}}}
    with pytest.raises(ValueError, match=r"edge\(s\) \['bc'\] forbid 'rail', which the other"):
        load_user_line(tmp_path, description)


@pytest.mark.parametrize(("file", "content", "message"), [
    ("example_user_line.net.xml", b"root:x:0:0:root:/root:/bin/bash\n", "not a SUMO net"),
    ("example_user_line.net.xml", b"\x00\xff garbage", "not a SUMO net"),
    ("example_user_line.net.xml", b"<routes/>\n", "not a SUMO net (no edges)"),
    ("example_user_line.add.xml", b"<additional><trainStop", "not an additional file"),
])
def test_a_file_that_is_not_what_it_should_be_is_one_line(
        tmp_path: Path, file: str, content: bytes, message: str) -> None:
    """A net or stops file that is not one (another file, garbage, another XML) is refused
    naming the file, as a ValueError the study loader turns into one line (issue 14)."""
    folder = tmp_path / "example_user_line"
    shutil.copytree(EXAMPLE_FOLDER, folder)
    (folder / file).write_bytes(content)
    with pytest.raises(ValueError, match=f"^{re.escape(file)}: {re.escape(message)}"):
        load_user_line(folder)
