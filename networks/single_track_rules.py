"""The rules a corridor's single-track intervals obey (``CorridorSpec.single_track_m``).

Pure chainage checks, apart from the layout (``networks.single_track``) so that the spec can run
them without importing the layout. An interval ``(start_m, end_m)`` is single track; the down
track's turnouts onto it span ``SWITCH_LENGTH_M`` beyond each end (``down_spans_m``), in the
loops. Refusals name ``single_track_m``:

- each interval finite and at least a turnout long, in chainage order with a loop of at least
  two turnouts between two of them;
- no interval end strictly on an up platform (the ``platform_length_m`` before a station's
  chainage: the up edge ending at the station holds it);
- a station is on the single track when its up platform lies on an interval (``on_single_track``:
  down then shares that platform); any other station's down platform (the ``platform_length_m``
  after its chainage), and always the first and last stations', clear of down's spans;
- no speed-limit or curve end strictly inside a turnout (a turnout is one edge).

>>> check_single_track(((2000.0, 2040.0),), (0.0, 5000.0), 250.0, ())
Traceback (most recent call last):
...
ValueError: single_track_m: interval (2000.0, 2040.0) must be finite and at least 50.0 m long
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from typing import Final

from networks.geometry import CHAINAGE_TOL_M

__all__ = ["SWITCH_LENGTH_M", "check_single_track", "down_spans_m", "on_single_track"]

#: Chainage a down-track turnout onto the single track spans: an assumed LRT turnout (4 m track
#: spacing over 50 m: arcs of 139.6 m radius either side of a 6.9 degree straight,
#: ``networks.single_track.turnout_offset_m``).
SWITCH_LENGTH_M: Final = 50.0
_TOL_M: Final = CHAINAGE_TOL_M
_Intervals = Sequence[tuple[float, ...]]


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def down_spans_m(intervals: _Intervals) -> tuple[tuple[float, float], ...]:
    """Where down leaves its own track: each interval with its two turnouts."""
    return tuple((s - SWITCH_LENGTH_M, e + SWITCH_LENGTH_M) for s, e in intervals)


def on_single_track(intervals: _Intervals, station_m: float, platform_length_m: float) -> bool:
    """Whether a station's up platform (up to its chainage) lies on a single-track interval."""
    return any(
        station_m - platform_length_m >= s - _TOL_M and station_m <= e + _TOL_M
        for s, e in intervals
    )


def check_single_track(
    intervals: _Intervals,
    stations_m: Sequence[float],
    platform_length_m: float,
    cuts_m: Sequence[float],
) -> None:
    """All the rules (module docstring); ``cuts_m`` are the speed-limit and curve ends."""
    sw_m = SWITCH_LENGTH_M
    for interval in intervals:
        _require(len(interval) == 2, f"single_track_m: intervals are (start_m, end_m): {interval}")
        start_m, end_m = interval
        _require(
            math.isfinite(start_m) and math.isfinite(end_m) and end_m - start_m >= sw_m,
            f"single_track_m: interval {interval} must be finite and at least {sw_m} m long",
        )
    for a, b in pairwise(intervals):
        _require(
            b[0] - a[1] >= 2.0 * sw_m - _TOL_M,
            f"single_track_m: intervals must be in chainage order with a loop of at least "
            f"{2.0 * sw_m} m (two turnouts) between them: {a}, {b}",
        )
    _check_platforms(intervals, stations_m, platform_length_m)
    for start_m, end_m in intervals:
        for lo_m, hi_m in ((start_m - sw_m, start_m), (end_m, end_m + sw_m)):
            _require(
                not any(lo_m + _TOL_M < c < hi_m - _TOL_M for c in cuts_m),
                f"single_track_m: a speed-limit or curve section ends in the turnout "
                f"{lo_m}-{hi_m} m",
            )


def _check_platforms(
    intervals: _Intervals, stations_m: Sequence[float], platform_length_m: float
) -> None:
    """No interval end on an up platform; down platforms of loop stations clear of down's spans."""
    p_m, tol_m = platform_length_m, _TOL_M
    for number, s_m in enumerate(stations_m, start=1):
        for end_m in (c for interval in intervals for c in interval):
            _require(
                not s_m - p_m + tol_m < end_m < s_m - tol_m,
                f"single_track_m: {end_m} m is on the up platform of Station {number}",
            )
        if on_single_track(intervals, s_m, p_m) and number not in (1, len(stations_m)):
            continue
        for (start_m, end_m), (lo_m, hi_m) in zip(intervals, down_spans_m(intervals), strict=True):
            _require(
                not (s_m < hi_m - tol_m and s_m + p_m > lo_m + tol_m),
                f"single_track_m: interval ({start_m}, {end_m}) with its turnouts "
                f"({SWITCH_LENGTH_M} m beyond each end) covers the down platform of Station "
                f"{number}, which stays on double track",
            )
