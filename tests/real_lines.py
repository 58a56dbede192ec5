"""The line.toml of each real net in tests/data/nets, derived from its ptlines.xml.

Each net's line, both directions, by networks.ptlines (the rules are in its docstring); run
``.venv/bin/python tests/real_lines.py`` to write the files again (test_real_nets checks that
they are what this derives). Imported as a plain module by test_real_nets.

- RE70: the two RE 70 ptLines as written, one stop (Oberstaufen) each: the cut-out has no other.
- brockenbahn: the import leaves the line one-way up to Schierke (28698466#0 and 1391250182 have
  no way back, and the ptLine breaks at 10513470#1 after Drei Annen Hohne, which nothing
  connects on to Schierke). Up is the Brockenbahn ptLine's drivable part, through Schierke on
  the loop track its stop names; down comes from the Brocken side through Schierke's main
  track to the loop's end (line_through), so the two pass at Schierke and share the single
  track to the Brocken.
- jena_tram: tram line 3, its two ptLines; outbound extended back to the Winzerla stop its
  ptLine names and 150 m behind it.
- s42_ring: the S42 ptLine's lap, cut between Schönhauser Allee and Gesundbrunnen; down is the
  same single bidirectional track the other way round (the S41 direction).
"""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Final

import sumolib

from networks.ptlines import (
    LineRoute,
    Stop,
    line_through,
    line_toml,
    ptline_route,
    read_ptlines,
    read_stops,
    reversed_line,
)

NETS: Final = Path(__file__).resolve().parent / "data" / "nets"
NET_FILE: Final = "net.net.xml"
STOPS_FILE: Final = "stops.add.xml"
JENA_ENTRY_M: Final = 150.0  # behind the outbound Winzerla stop: room for a tram
COMMENT_WIDTH: Final = 96

Directions = dict[str, LineRoute]
Recipe = Callable[[Any, Mapping[str, Stop], Mapping[str, Any]], tuple[str, Directions]]


def _re70(net: Any, stops: Mapping[str, Stop], lines: Mapping[str, Any]) -> tuple[str, Directions]:
    up, down = (ptline_route(net, stops, lines[k]) for k in ("13058433", "1878825"))
    return ("RE 70 at Oberstaufen: up = ptLine 13058433 (Lindau => Kempten => München),\n"
            "down = ptLine 1878825 (München => Kempten => Lindau).", {"up": up, "down": down})


def _brockenbahn(net: Any, stops: Mapping[str, Stop], lines: Mapping[str, Any]
                 ) -> tuple[str, Directions]:
    up = ptline_route(net, stops, lines["54455"])
    down = line_through(net, stops, "1238028805#0", ["1422731752"], "1238028805#4", "rail")
    return ("Brockenbahn (HSB) at Schierke: up = the drivable part of ptLine 54455 (towards the\n"
            f"Brocken; its stops {', '.join(up.skipped)} at Drei Annen Hohne are cut off: the\n"
            "import connects nothing from there to Schierke); down = from the Brocken side\n"
            "through Schierke's main track (no ptLine: the import has no way on down the valley).",
            {"up": up, "down": down})


def _jena_tram(net: Any, stops: Mapping[str, Stop], lines: Mapping[str, Any]
               ) -> tuple[str, Directions]:
    up = ptline_route(net, stops, lines["147373"])
    down = ptline_route(net, stops, lines["3474899"], entry_m=JENA_ENTRY_M)
    return ("Jena tram line 3: up = ptLine 147373 (Lobeda-Ost => Winzerla),\n"
            "down = ptLine 3474899 (Winzerla => Lobeda-Ost) from the Winzerla stop it names.",
            {"up": up, "down": down})


def _s42_ring(net: Any, stops: Mapping[str, Stop], lines: Mapping[str, Any]
              ) -> tuple[str, Directions]:
    up = ptline_route(net, stops, lines["14983"])
    down = reversed_line(net, stops, up, "rail_urban")
    return ("Berlin S-Bahn ring: up = one lap of ptLine 14983 (S42, counter-clockwise),\n"
            "down = the same track clockwise (S41); the lap is cut between Schönhauser Allee\n"
            "and Gesundbrunnen.", {"up": up, "down": down})


RECIPES: Final[dict[str, Recipe]] = {
    "RE70": _re70,
    "brockenbahn": _brockenbahn,
    "jena_tram": _jena_tram,
    "s42_ring": _s42_ring,
}


def derive(name: str) -> tuple[str, Directions]:
    """(comment, directions) of one net's line."""
    folder = NETS / name
    net = sumolib.net.readNet(str(folder / NET_FILE))
    stops = read_stops(net, folder / STOPS_FILE)
    lines = {line.ptline_id: line for line in read_ptlines(folder / "ptlines.xml")}
    comment, directions = RECIPES[name](net, stops, lines)
    for direction, line in directions.items():
        names = " - ".join(stops[s].name for s in line.stops)
        comment += "\n" + textwrap.fill(f"{direction} ({line.length_m / 1000.0:.2f} km): {names}",
                                        width=COMMENT_WIDTH, subsequent_indent="    ")
    return comment, directions


def line_text(name: str) -> str:
    """The line.toml text of one net."""
    comment, directions = derive(name)
    header = (f"{comment}\nWritten by tests/real_lines.py from ptlines.xml "
              "(networks.ptlines); do not edit by hand.")
    return line_toml(directions, net_file=NET_FILE, additional_file=STOPS_FILE, comment=header)


def main() -> int:
    for name in RECIPES:
        (NETS / name / "line.toml").write_text(line_text(name), encoding="utf-8")
        print(f"wrote {NETS / name / 'line.toml'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
