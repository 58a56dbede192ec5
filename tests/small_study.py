"""A small study (3 stations, 4 trains up, fixed and moving block) for the tests that run a
whole sweep through the CLI or the engine: test_engine and test_processes."""

from __future__ import annotations

from typing import Final

#: The sweep axis test_engine adds (two sweep points).
SPEED_AXIS: Final = 'axes = { "network.mas_mps" = ["40 mph", "50 mph"] }\n'


def small_study(*, axes: bool = False) -> str:
    """The study's text, with ``SPEED_AXIS`` in its ``[sweep]`` if ``axes``."""
    return f"""name = "small"
[network]
n_stations = 3
station_spacing_m = 1500.0
exit_track_m = 1500.0
[timetable]
trains_per_direction = 4
dwell_s = 20.0
directions = ["up"]
[[schemes]]
type = "fixed-block"
[[schemes]]
type = "moving-block-worst-case"
[sweep]
coarse_headways_s = [40.0, 80.0, 160.0]
resolution_s = 5.0
{SPEED_AXIS if axes else ""}[simulation]
seed = 7
"""
