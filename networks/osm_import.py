"""An OSM file to a user-network folder in one step (``capacity import-osm``).

1. **netconvert** (SUMO's own OSM import) with the railway options of SUMO's own OSM railway
   tests (``OSM_OPTIONS``): topology repair (``--railway.topology.repair``: track made
   bidirectional where the public-transport lines' stops, switches approached both ways and
   buffer stops need it to connect: netconvert's NBRailwayTopologyAnalyzer), OSM's rail
   signals as ``rail_signal`` nodes (netconvert's default), junction-internal lanes (its
   default too), the stops (``--ptstop-output``, trainStops) and the public-transport lines
   (``--ptline-output``): ``net.net.xml``, ``stops.add.xml`` and ``ptlines.xml``.
2. **Lines**, by networks.ptline_lines: the ptLines grouped by their ``line`` (the route's
   ``ref``), each group up to two directions, ``up`` and ``down`` (a ptLine each, else up the
   other way over the same tracks, else up alone), every guess in the line's notes.
3. **Files**, per line: ``<line>.line.toml`` (networks.user, the folder's net and stops) and
   ``<line>.study.toml``, a small study of it both ways (fixed block on the net's signals and
   moving block, worst-case SBD, 3 trains each way, the generic EMU: edit it for the line's
   own trains), scanning headways and offsets where the directions share track.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import sumolib

from networks.ptline_lines import DerivedLine, derived_line, ptline_groups
from networks.ptlines import line_toml, read_stops

__all__ = ["import_osm"]

NET_FILE: Final = "net.net.xml"
STOPS_FILE: Final = "stops.add.xml"
PTLINES_FILE: Final = "ptlines.xml"
OSM_OPTIONS: Final = ("--railway.topology.repair",)
STUDY_TEMPLATE: Final = """\
# {title}: an OSM import (capacity import-osm) as a user network, both ways.
# The trains are the generic EMU of the library: give the line's own (docs/reference/study-file.md).
name = "{slug}"

[network]
name = "user"
folder = "{slug}.line.toml"

[rolling_stock]
name = "emu"

[timetable]
trains_per_direction = 3
dwell_s = 30.0
directions = {directions}

{fixed_block}[[schemes]]
type = "moving-block-worst-case"

[sweep]
{sweep}resolution_s = 10.0
"""
BISECTION: Final = "coarse_headways_s = [60.0, 120.0, 240.0, 480.0, 960.0]\n"
#: Both ways over the same track: where they pass moves with the headway and the offset
#: between the directions (docs/models/headway-search.md), so the search scans both.
SCAN: Final = ('search = "scan"  # both directions share track\n'
               "scan_from_s = 120.0\nscan_to_s = 1200.0\nscan_step_s = 120.0\n")


FIXED_BLOCK: Final = '[[schemes]]\ntype = "fixed-block"\n\n'
NO_SIGNALS: Final = "# no fixed-block scheme: the net has no rail signals\n\n"


def import_osm(osm_file: Path, out: Path, only: Sequence[str] = ()) -> list[DerivedLine]:
    """Import ``osm_file`` into the folder ``out`` (module docstring); ``only``: the lines to
    keep, by ``line`` ref or name (none: every line).  ValueError: netconvert refused the file,
    or no line could be made (nothing is written then)."""
    with tempfile.TemporaryDirectory(prefix="import-osm-") as tmp_name:
        tmp = Path(tmp_name)
        _netconvert(osm_file, tmp)
        net = sumolib.net.readNet(str(tmp / NET_FILE))
        if not ((tmp / STOPS_FILE).is_file() and (tmp / PTLINES_FILE).is_file()):
            raise ValueError("netconvert found no public-transport line or stop in it")
        stops = read_stops(net, tmp / STOPS_FILE)
        groups = ptline_groups(tmp / PTLINES_FILE, only)
        lines = [line for key, ptlines in groups.items()
                 if (line := derived_line(net, stops, key, ptlines)) is not None]
        if not lines:
            raise ValueError(f"no line with a stop could be made from its "
                             f"{sum(len(g) for g in groups.values())} ptLine(s)")
        out.mkdir(parents=True, exist_ok=True)
        for name in (NET_FILE, STOPS_FILE, PTLINES_FILE):
            shutil.move(tmp / name, out / name)
    signalled = any(n.getType() == "rail_signal" for n in net.getNodes())
    for line in lines:
        _write(out, net, line, signalled)
    return lines


def _netconvert(osm_file: Path, out: Path) -> None:
    command = [sumolib.checkBinary("netconvert"), "--osm-files", str(osm_file),
               "-o", str(out / NET_FILE), "--ptstop-output", str(out / STOPS_FILE),
               "--ptline-output", str(out / PTLINES_FILE), *OSM_OPTIONS]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        first = next((ln for ln in result.stderr.splitlines() if ln.strip()), "no message")
        raise ValueError(f"netconvert refused it: {first}")


def _write(out: Path, net: Any, line: DerivedLine, signalled: bool) -> None:
    comment = (f"{line.title}: written by capacity import-osm from {PTLINES_FILE} "
               "(networks.ptlines).\n" + "\n".join(line.notes))
    (out / f"{line.slug}.line.toml").write_text(
        line_toml(line.directions, net_file=NET_FILE, additional_file=STOPS_FILE,
                  comment=comment), encoding="utf-8")
    directions = "[" + ", ".join(f'"{d}"' for d in line.directions) + "]"
    title = line.title.replace("\n", " ")
    fixed_block = FIXED_BLOCK if signalled else NO_SIGNALS
    sweep = SCAN if _share_track(net, line) else BISECTION
    (out / f"{line.slug}.study.toml").write_text(
        STUDY_TEMPLATE.format(title=title, slug=line.slug, directions=directions,
                              fixed_block=fixed_block, sweep=sweep), encoding="utf-8")


def _share_track(net: Any, line: DerivedLine) -> bool:
    """Whether the line's down direction runs over a bidi partner of one of up's edges."""
    down = line.directions.get("down")
    if down is None:
        return False
    partners = {b.getID() for e in line.directions["up"].route
                if (b := net.getEdge(e).getBidi()) is not None}
    return bool(partners & set(down.route))
