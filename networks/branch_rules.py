"""A branch joining the trunk of a generated corridor (``CorridorSpec.branch``): its value type,
the junction's geometry and the rules it obeys.

Pure chainage checks, apart from the layout (``networks.branch``), so that the spec can run them
without importing the layout. A branch is double track, joining the trunk at trunk chainage
``junction_m``: the branch's up track (trains towards the junction, then up the trunk) merges
into the trunk's up track there, the trunk's down track diverges onto the branch's down track.
The branch lies to the right of the trunk seen running up, so with right-hand running the
branch's down track crosses the trunk's up track: on the level (``junction = "flat"``, a diamond)
or over it (``"flyover"``). Chainage along the branch (branch chainage) runs from the junction.

Junction geometry (an assumed LRT double junction): the branch's down track leaves the trunk's
down track on an arc of ``JUNCTION_RADIUS_M`` over ``JUNCTION_CURVE_M`` of branch chainage, then
runs straight; its up track is the same alignment ``track_spacing_m`` to the left (seen running
away from the junction), tangent to the trunk's up track at the junction. The down track
crosses the trunk's up track ``diamond_m`` before the junction. Refusals name the study key:

- ``branch_junction_m``: the junction zone (``trunk_zone_m``: from the trunk up track's junction
  signal before the crossing to the trunk down track's one after the junction) lies between two
  stations clear of their platforms, on straight, level double track at least
  ``JUNCTION_CLEAR_M`` from single track and its turnouts;
- ``branch_station_positions_m``: at least one station, strictly increasing, the first one's
  platforms beyond the branch's junction signal (``branch_zone_m``), a platform length apart.

>>> BranchSpec(5000.0, [1500, 3000]).length_m  # lists as TOML gives them
3000.0
>>> [round(v, 3) for v in diamond_m(4.0)]  # trunk chainage before the junction, branch chainage
[48.826, 49.044]
>>> BranchSpec(5000.0, (1500.0,), "level")
Traceback (most recent call last):
...
ValueError: branch_junction: must be "flat" or "flyover", not 'level'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from typing import Final, Protocol

from networks.geometry import CHAINAGE_TOL_M, Section
from networks.single_track_rules import down_spans_m

__all__ = [
    "BRANCH_ROUTES",
    "JUNCTION_CLEAR_M",
    "JUNCTION_CURVE_M",
    "JUNCTION_KINDS",
    "JUNCTION_RADIUS_M",
    "JUNCTION_SIGNAL_M",
    "BranchSpec",
    "Trunk",
    "branch_of",
    "branch_zone_m",
    "check_branch",
    "diamond_m",
    "trunk_zone_m",
]

#: The routes a branch adds to "up" and "down" (``networks.branch``).
BRANCH_ROUTES: Final = ("branch_up", "branch_down")
JUNCTION_KINDS: Final = ("flat", "flyover")
#: Radius of the branch's down track through the junction curve (its up track: this less the
#: track spacing), an assumed LRT junction; the curve turns 0.5 rad (28.6 degrees).
JUNCTION_RADIUS_M: Final = 300.0
JUNCTION_CURVE_M: Final = 150.0  # branch chainage of the junction curve
#: A junction signal stands this far before the crossing (trunk up, branch up: where the tracks
#: are a track spacing apart) or the diverging switch (trunk down); about 3.9 m clear there.
JUNCTION_SIGNAL_M: Final = 20.0
#: No other signal within this of the junction's signals and switches (no block a few metres
#: long), as ``networks.single_track`` keeps 50 m from its switches.
JUNCTION_CLEAR_M: Final = 50.0
_TOL_M: Final = CHAINAGE_TOL_M


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


@dataclass(frozen=True, slots=True)
class BranchSpec:
    """A branch: the trunk chainage of its junction, its stations by branch chainage (the last
    is its far end, ``length_m``; entry and exit tracks beyond it as on the trunk) and the
    junction's kind, "flat" or "flyover" (module docstring)."""

    junction_m: float
    station_positions_m: tuple[float, ...]
    junction: str = "flat"

    def __post_init__(self) -> None:
        try:
            positions = tuple(float(v) for v in self.station_positions_m)
            junction_m = float(self.junction_m)
        except (TypeError, ValueError):
            raise ValueError("branch_station_positions_m: must be a list of numbers") from None
        object.__setattr__(self, "station_positions_m", positions)
        object.__setattr__(self, "junction_m", junction_m)
        _require(math.isfinite(junction_m), "branch_junction_m: must be finite")
        _require(bool(positions), "branch_station_positions_m: the branch needs a station")
        _require(
            all(math.isfinite(p) for p in positions)
            and positions[0] > 0.0
            and all(b > a for a, b in pairwise(positions)),
            "branch_station_positions_m: must be finite, > 0 and strictly increasing",
        )
        _require(
            self.junction in JUNCTION_KINDS,
            f'branch_junction: must be "flat" or "flyover", not {self.junction!r}',
        )

    @property
    def length_m(self) -> float:
        """Branch chainage of its far (last) station."""
        return self.station_positions_m[-1]

    @property
    def flat(self) -> bool:
        return self.junction == "flat"


def branch_of(
    junction_m: float | None, station_positions_m: tuple[float, ...], junction: str | None
) -> BranchSpec | None:
    """The branch of the study file's three keys (None: none of them given)."""
    if junction_m is None:
        _require(
            not station_positions_m and junction is None,
            "branch_junction_m: a branch needs its junction chainage (with "
            "branch_station_positions_m and branch_junction)",
        )
        return None
    return BranchSpec(junction_m, station_positions_m, junction or "flat")


def diamond_m(spacing_m: float) -> tuple[float, float]:
    """Where the branch's down track crosses the trunk's up track: (trunk chainage before the
    junction, branch chainage), on the junction curve (arc of ``JUNCTION_RADIUS_M`` whose
    offset from its tangent reaches the track spacing)."""
    r_m = JUNCTION_RADIUS_M
    angle = math.acos(1.0 - spacing_m / r_m)
    return r_m * math.sin(angle), r_m * angle


def trunk_zone_m(branch: BranchSpec, spacing_m: float) -> tuple[float, float]:
    """Trunk chainages from the up track's junction signal to the down track's."""
    back_m, _ = diamond_m(spacing_m)
    return branch.junction_m - back_m - JUNCTION_SIGNAL_M, branch.junction_m + JUNCTION_SIGNAL_M


def branch_zone_m(spacing_m: float) -> float:
    """Branch chainage of the branch up track's junction signal (the end of the junction)."""
    return diamond_m(spacing_m)[1] + JUNCTION_SIGNAL_M


class Trunk(Protocol):
    """What the rules read of the corridor (``networks.corridor.CorridorSpec``)."""

    @property
    def branch(self) -> BranchSpec | None: ...
    @property
    def track_spacing_m(self) -> float: ...
    @property
    def platform_length_m(self) -> float: ...
    @property
    def station_chainages_m(self) -> tuple[float, ...]: ...
    @property
    def curves(self) -> tuple[Section, ...]: ...
    @property
    def elevation_points_m(self) -> tuple[tuple[float, float], ...]: ...
    @property
    def single_track_m(self) -> tuple[tuple[float, float], ...]: ...
    def elevation_m(self, chainage_m: float) -> float: ...


def check_branch(spec: Trunk) -> None:
    """All the rules (module docstring) of ``spec.branch``, if any."""
    branch = spec.branch
    if branch is None:
        return
    widest_m = JUNCTION_RADIUS_M * (1.0 - math.cos(JUNCTION_CURVE_M / JUNCTION_RADIUS_M))
    _require(
        spec.track_spacing_m < widest_m,
        f"branch_junction_m: track_spacing_m must be below {widest_m:.1f} m (the junction curve)",
    )
    lo_m, hi_m = trunk_zone_m(branch, spec.track_spacing_m)
    zone = f"branch_junction_m: the junction ({lo_m:g}-{hi_m:g} m with its signals)"
    p_m, stations_m = spec.platform_length_m, spec.station_chainages_m
    _require(
        any(a + p_m <= lo_m + _TOL_M and hi_m <= b - p_m + _TOL_M for a, b in pairwise(stations_m)),
        f"{zone} must lie between two stations, clear of their platforms ({p_m:g} m each side)",
    )
    for start_m, end_m, radius_m in spec.curves:
        _require(
            end_m <= lo_m + _TOL_M or start_m >= hi_m - _TOL_M,
            f"{zone} must lie on straight track: curve ({start_m:g}, {end_m:g}, {radius_m:g})",
        )
    breaks_m = [c for c, _ in spec.elevation_points_m if lo_m + _TOL_M < c < hi_m - _TOL_M]
    _require(
        not breaks_m and abs(spec.elevation_m(lo_m) - spec.elevation_m(hi_m)) <= _TOL_M,
        f"{zone} must be level: a gradient covers it",
    )
    for (start_m, end_m), (a_m, b_m) in zip(
        spec.single_track_m, down_spans_m(spec.single_track_m), strict=True
    ):
        _require(
            b_m + JUNCTION_CLEAR_M <= lo_m + _TOL_M or a_m - JUNCTION_CLEAR_M >= hi_m - _TOL_M,
            f"{zone} must lie on double track, {JUNCTION_CLEAR_M:g} m or more from single track "
            f"({start_m:g}, {end_m:g}) and its turnouts",
        )
    _check_branch_stations(branch, spec.track_spacing_m, p_m)


def _check_branch_stations(branch: BranchSpec, spacing_m: float, platform_m: float) -> None:
    first_m = branch_zone_m(spacing_m) + platform_m
    _require(
        branch.station_positions_m[0] >= first_m - _TOL_M,
        f"branch_station_positions_m: the first station must be at least {first_m:.1f} m from "
        f"the junction (its platforms beyond the junction signal), not "
        f"{branch.station_positions_m[0]:g} m",
    )
    _require(
        all(b - a >= platform_m - _TOL_M for a, b in pairwise(branch.station_positions_m)),
        f"branch_station_positions_m: stations must be at least a platform ({platform_m:g} m) "
        f"apart",
    )
