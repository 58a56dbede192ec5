"""A small study (3 stations, trains up, fixed and moving block) for the tests that run a
whole sweep through the CLI or the engine: test_engine, test_processes and
test_deterministic_outputs; and what they read of its output folder."""

from __future__ import annotations

from pathlib import Path
from typing import Final

#: The sweep axis test_engine adds (two sweep points).
SPEED_AXIS: Final = 'axes = { "network.mas_mps" = ["40 mph", "50 mph"] }\n'


def small_study(*, axes: bool = False, name: str = "small", spacing_m: float = 1500.0,
                trains: int = 4, resolution_s: float = 5.0) -> str:
    """The study's text, with ``SPEED_AXIS`` in its ``[sweep]`` if ``axes``; its stations
    ``spacing_m`` apart (its exit track as long), ``trains`` trains."""
    return f"""name = "{name}"
[network]
n_stations = 3
station_spacing_m = {spacing_m:.1f}
exit_track_m = {spacing_m:.1f}
[timetable]
trains_per_direction = {trains}
dwell_s = 20.0
directions = ["up"]
[[schemes]]
type = "fixed-block"
[[schemes]]
type = "moving-block-worst-case"
[sweep]
coarse_headways_s = [40.0, 80.0, 160.0]
resolution_s = {resolution_s:.1f}
{SPEED_AXIS if axes else ""}[simulation]
seed = 7
"""


def finished_runs(out: Path) -> set[str]:
    """The keys of the finished runs kept in an output folder (no staging, no failures)."""
    runs = out / "runs"
    if not runs.is_dir():
        return set()
    return {p.name for p in runs.iterdir()
            if p.is_dir() and not p.name.startswith(".") and "." not in p.name}
