"""Our minimum headway against plain SUMO's own rail signals on small generated lines: the same
study, search and verdict on both sides, braking matched (docs/benchmarks.md, "Cross-check
against plain SUMO"; the machinery is tests/benchmarks/sumo_crosscheck.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from benchmarks.sumo_crosscheck import Comparison

pytestmark = pytest.mark.integration

#: Issue 12 item 8's acceptance target: ours within 5 % of SUMO's minimum headway.
TARGET_REL = 0.05
#: Ours' lone train runs 1 s longer from its insertion and 2-3 s longer per stop (its stop
#: approach is more cautious than SUMO's: docs/benchmarks.md); 1.3 % on the bench's double track.
LONE_RUN_REL = 0.02
#: benchmarks.sumo_crosscheck.Layout's arguments, by case
LAYOUTS: dict[str, dict[str, Any]] = {
    # 4 stations 2 km apart, 1000 m blocks (above the 635 m braking distance at the MAS)
    "double track": {
        "network": {"n_stations": 4, "station_spacing_m": 2000.0, "exit_track_m": 1500.0},
        "directions": ("up",), "trains": 6,
        "sweep": {"coarse_headways_s": [90.0, 120.0, 180.0], "resolution_s": 2.0}},
    # 6 km, stations at 0, 3000 and 6000 m, a 600 m passing loop around the middle one; both
    # directions, the scan at two offsets
    "single track, 1 loop": {
        "network": {"n_stations": 3, "station_spacing_m": 3000.0, "exit_track_m": 1500.0,
                    "single_track_m": [[300.0, 2700.0], [3300.0, 5700.0]]},
        "directions": ("up", "down"), "trains": 4, "length_m": 90.0,
        "sweep": {"search": "scan", "scan_headways_s": [300.0, 400.0, 500.0],
                  "offsets": [0.0, 0.5], "resolution_s": 5.0}},
    # 4 km, stations at 0, 2000 and 4000 m, the last a scissors stub terminal: 800 ft trains
    # take its platforms in turn and turn back as the down trains after a 2-minute layover;
    # 3 aspects, so that the 50 m scissors block does not bind the horizon
    "terminal": {
        "network": {"n_stations": 3, "station_spacing_m": 2000.0, "exit_track_m": 1500.0,
                    "terminal": "scissors"},
        "directions": ("up", "down"), "trains": 4, "layover_s": 120.0, "aspects": 3,
        "sweep": {"coarse_headways_s": [120.0, 180.0, 240.0], "resolution_s": 2.0}},
}
@pytest.fixture(scope="module", params=list(LAYOUTS))
def comparison(request: pytest.FixtureRequest) -> Comparison:
    """Both sides' searches on one case, shared by the tests of this module."""
    from benchmarks.sumo_crosscheck import Layout, compare  # libsumo: only when it runs

    name: str = request.param
    return compare(Layout(name, **LAYOUTS[name]), jobs=2)


def test_both_searches_end_and_the_lone_trains_agree(comparison: Comparison) -> None:
    """Both searches end in a failing/passing bracket, and each direction's lone train takes
    as long on both sides, to LONE_RUN_REL."""
    c = comparison
    assert c.sumo.result.status == c.ours.result.status == "ok"
    for key, sumo_s in c.sumo.result.unimpeded_s.items():
        assert c.ours.result.unimpeded_s[key] == pytest.approx(sumo_s, rel=LONE_RUN_REL)


def test_our_minimum_headway_is_within_5_percent_of_plain_sumo(comparison: Comparison) -> None:
    """Ours within 5 % of SUMO's minimum headway (measured: 144 s against 140 s on the double
    track, 335 s against 340 s on the loop line, 198 s against 194 s at the terminal)."""
    c = comparison
    assert c.ours.min_headway_s == pytest.approx(c.sumo.min_headway_s, rel=TARGET_REL)
