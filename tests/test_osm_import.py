"""``capacity import-osm`` on plain OSM files of SUMO's own netconvert tests (tests/data/osm,
SOURCE.txt in each folder): SUMO's netconvert, then a line.toml and a study per line
(networks.osm_import), which ``validate`` accepts and ``run`` simulates."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Final

import pytest

from capacity.run.results import load_table
from capacity_cli import main
from networks.user import load_user_line

pytestmark = pytest.mark.integration

OSM: Final = Path(__file__).resolve().parent / "data" / "osm"


def _cli(*args: str | Path) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def test_a_line_both_ways_over_shared_track(tmp_path: Path) -> None:
    """inconsistent_directions: one ptLine (S1) over track the import makes both ways: down is
    up the other way, the study scans headways and offsets, fixed block on its signal."""
    code, out, _ = _cli("import-osm", OSM / "inconsistent_directions" / "osm.xml",
                        "--out", tmp_path)
    assert code == 0 and out.startswith("S1 (S1: S Wannsee => S Oranienburg): up 1.86 km")
    assert {p.name for p in tmp_path.iterdir()} == {
        "net.net.xml", "stops.add.xml", "ptlines.xml", "S1.line.toml", "S1.study.toml"}
    line = load_user_line(tmp_path / "S1.line.toml")
    assert [d.name for d in line.directions] == ["up", "down"]
    study = (tmp_path / "S1.study.toml").read_text(encoding="utf-8")
    assert 'search = "scan"' in study and 'type = "fixed-block"' in study
    code, _, err = _cli("validate", tmp_path / "S1.study.toml")
    assert code == 0 and "LRV of Thurston 2012" in err  # the EMU borrows the LRV's values


@pytest.mark.filterwarnings("ignore:Glyph .* missing from font")  # its stations' names
def test_a_one_way_import_runs_one_direction(tmp_path: Path) -> None:
    """single_way: the import leaves the line's one way one-way, both ptLines on it the same
    way, and no signals: up alone, moving block only; it runs, no collision, no overrun."""
    code, out, _ = _cli("import-osm", OSM / "single_way" / "osm.xml", "--out", tmp_path)
    assert code == 0 and "left out: it runs the same way as up over the same edges" in out
    study = tmp_path / "1.study.toml"
    assert 'directions = ["up"]' in study.read_text(encoding="utf-8")
    code, _, _ = _cli("run", study, "--out", tmp_path / "out", "--jobs", "1")
    summary = load_table(tmp_path / "out", "summary")
    assert code == 0 and list(summary["scheme"]) == ["moving-block-worst-case"]
    assert (summary["overruns"] == 0).all() and (summary["status"] == "ok").all()


@pytest.mark.parametrize(("text", "line", "message"), [
    ("not an OSM file", (), "netconvert refused it"),
    (None, ("U9",), "no line with a stop could be made from its 0 ptLine(s)"),
])
def test_bad_input_is_one_line_and_nothing_is_written(
        tmp_path: Path, text: str | None, line: tuple[str, ...], message: str) -> None:
    source = OSM / "single_way" / "osm.xml"
    if text is not None:
        source = tmp_path / "bad.osm"
        source.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    flags = [a for name in line for a in ("--line", name)]
    code, _, err = _cli("import-osm", source, "--out", out, *flags)
    assert code == 2 and message in err and len(err.splitlines()) == 1
    assert not out.exists()
