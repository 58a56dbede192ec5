"""Track database for the on-board models: one running direction of a line, by route position.

A *route position* is the distance in metres from the start of the direction's first edge, counting
the internal junction lanes between edges exactly as SUMO's ``vehicle.getDistance`` does, so that
``route_position_m(getRoadID, getLanePosition) == departPos + getDistance`` for a train on the
route.  Speed limits and grades are piecewise constant over sections that start at the given
positions; a grade is in percent, positive uphill in the running direction.  Signals are given by
the route position of the point a train's front reaches them.  Curves are sections of constant
radius (either hand); their degree of curvature is TTCI's (PBEA v3.3 F3.4.2): the heading change
in degrees over 100 ft of track, summed as absolute values.

This module is pure (no SUMO imports); ``networks.trackdb`` derives a database from a SUMO network.

>>> db = TrackDatabase(
...     direction="up", edges=("a", "b"), edge_start_m=(0.0, 100.1), length_m=300.1,
...     speed_starts_m=(0.0, 150.0), speed_limits_mps=(22.352, 11.176),
...     grade_starts_m=(0.0,), grades_pct=(0.0,),
...     stations=(Station("s1", "Station 1", stop_pos_m=250.0, platform_start_m=200.0),),
...     internal_edges=(":j_0",), internal_start_m=(100.0,), signal_positions_m=(100.0,))
>>> db.route_position_m("b", 10.0)
110.1
>>> db.route_position_m(":j_0", 0.05)
100.05
>>> db.speed_limit_mps(160.0)
11.176
>>> db.speed_limit_changes_after(0.0)
((150.0, 11.176),)
>>> [s.name for s in db.stations_after(251.0)]
[]
>>> import dataclasses
>>> curved = dataclasses.replace(db, curvature_sections=(CurveSection(100.0, 200.0, 500.0),))
>>> round(curved.curvature_deg_per_100ft(150.0), 4), curved.curvature_deg_per_100ft(99.0)
(3.4928, 0.0)
>>> round(curved.average_curvature_deg_per_100ft(150.0, 250.0), 4)  # F3.4.2: half on the curve
1.7464
>>> graded = dataclasses.replace(db, grade_starts_m=(0.0, 200.0), grades_pct=(0.0, 2.0))
>>> graded.average_grade_pct(150.0, 250.0), graded.average_grade_pct(-50.0, 50.0)  # F3.4.1
(1.0, 0.0)
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Final, Protocol

from capacity.core.units import M_PER_FT

__all__ = ["CURVATURE_ARC_FT", "CurveSection", "Station", "TrackDatabase", "TrackProfile"]

CURVATURE_ARC_FT: Final = 100.0  # TTCI PBEA v3.3 F3.4.2: degrees turned per 100 ft of track


class TrackProfile(Protocol):
    """What the train physics reads of a track, by route position (STYLE.md §3)."""

    def speed_limit_mps(self, pos_m: float) -> float: ...

    def grade_pct(self, pos_m: float) -> float: ...

    def curvature_deg_per_100ft(self, pos_m: float) -> float: ...


@dataclass(frozen=True, slots=True)
class Station:
    """A platform on one running direction.

    ``stop_pos_m`` is the route position where the train's front stops (the platform end in the
    running direction); ``platform_start_m`` is where the platform begins. ``dwell_s`` is the
    station's own dwell, None for the timetable's.
    """

    station_id: str
    name: str
    stop_pos_m: float
    platform_start_m: float
    dwell_s: float | None = None

    def __post_init__(self) -> None:
        if not self.station_id:
            raise ValueError("station_id must not be empty")
        if not (math.isfinite(self.stop_pos_m) and math.isfinite(self.platform_start_m)):
            raise ValueError(f"station {self.station_id}: positions must be finite")
        if self.dwell_s is not None and not (math.isfinite(self.dwell_s) and self.dwell_s >= 0.0):
            raise ValueError(f"station {self.station_id}: dwell_s must be finite and >= 0")
        if self.platform_start_m > self.stop_pos_m:
            raise ValueError(
                f"station {self.station_id}: platform_start_m {self.platform_start_m} "
                f"is beyond stop_pos_m {self.stop_pos_m}"
            )

    @property
    def platform_length_m(self) -> float:
        """Platform length along the route."""
        return self.stop_pos_m - self.platform_start_m


@dataclass(frozen=True, slots=True)
class CurveSection:
    """A curve of constant ``radius_m`` over route positions ``[start_m, end_m)``, either hand.

    >>> c = CurveSection(0.0, 100.0, radius_m=500.0)
    >>> round(c.curvature_deg_per_100ft, 4), c.curvature_per_m
    (3.4928, 0.002)
    """

    start_m: float
    end_m: float
    radius_m: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.start_m, self.end_m, self.radius_m)):
            raise ValueError(f"curve {self}: values must be finite")
        if not (self.start_m < self.end_m and self.radius_m > 0.0):
            raise ValueError(f"curve {self}: needs start_m < end_m and radius_m > 0")

    @property
    def curvature_per_m(self) -> float:
        """Curvature 1 / radius (rad per m)."""
        return 1.0 / self.radius_m

    @property
    def curvature_deg_per_100ft(self) -> float:
        """Degree of curvature, TTCI PBEA v3.3 F3.4.2: degrees of heading over 100 ft."""
        return math.degrees(CURVATURE_ARC_FT * M_PER_FT / self.radius_m)


def _check_sections(name: str, starts_m: Sequence[float], values: Sequence[float]) -> None:
    """Sections start at 0, strictly increase, and have one finite value each."""
    if len(starts_m) != len(values):
        raise ValueError(f"{name}: {len(starts_m)} starts but {len(values)} values")
    if not starts_m or starts_m[0] != 0.0:
        raise ValueError(f"{name}: the first section must start at 0.0")
    if any(b <= a for a, b in pairwise(starts_m)):
        raise ValueError(f"{name}: section starts must be strictly increasing")
    if not all(math.isfinite(v) for v in (*starts_m, *values)):
        raise ValueError(f"{name}: starts and values must be finite")


def _check_edges(
    name: str, edges: Sequence[str], starts_m: Sequence[float], length_m: float
) -> None:
    """Edge ids are unique and their start positions sorted within [0, length_m]."""
    if len(edges) != len(starts_m):
        raise ValueError(f"{name}: {len(edges)} edges but {len(starts_m)} start positions")
    if len(set(edges)) != len(edges):
        raise ValueError(f"{name}: edge ids must be unique")
    if any(b < a for a, b in pairwise(starts_m)):
        raise ValueError(f"{name}: start positions must be sorted")
    if starts_m and not (starts_m[0] >= 0.0 and starts_m[-1] <= length_m):
        raise ValueError(f"{name}: start positions must lie within [0, length_m]")


@dataclass(frozen=True, slots=True)
class TrackDatabase:
    """One running direction: edges, speed-limit and grade sections, stations (running order).

    ``internal_edges``/``internal_start_m`` give the junction-internal edges (ids starting with
    ':') SUMO reports while a train's front is on a junction, at the route position where each
    begins (the end of the preceding edge). ``signal_positions_m`` are the route positions of the
    direction's signals in running order (a signal at a node stands at the end of the edge
    entering it); empty for an unsignalled line. ``curvature_sections`` are the curves in
    running order, not overlapping; tangent track between them.
    """

    direction: str
    edges: tuple[str, ...]
    edge_start_m: tuple[float, ...]
    length_m: float
    speed_starts_m: tuple[float, ...]
    speed_limits_mps: tuple[float, ...]
    grade_starts_m: tuple[float, ...]
    grades_pct: tuple[float, ...]
    stations: tuple[Station, ...]
    internal_edges: tuple[str, ...] = ()
    internal_start_m: tuple[float, ...] = ()
    signal_positions_m: tuple[float, ...] = ()
    curvature_sections: tuple[CurveSection, ...] = ()
    _start_by_edge_m: dict[str, float] = field(init=False, repr=False, compare=False)
    _stop_pos_m: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _curve_starts_m: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.direction:
            raise ValueError("direction must not be empty")
        if not self.edges or self.edge_start_m[:1] != (0.0,):
            raise ValueError("the route needs at least one edge, starting at 0.0")
        if not (math.isfinite(self.length_m) and self.length_m > 0.0):
            raise ValueError(f"length_m must be positive and finite, got {self.length_m}")
        _check_edges("edges", self.edges, self.edge_start_m, self.length_m)
        _check_edges("internal_edges", self.internal_edges, self.internal_start_m, self.length_m)
        if any(s[0] == ":" for s in self.edges) or any(s[0] != ":" for s in self.internal_edges):
            raise ValueError("internal edge ids start with ':', route edge ids do not")
        _check_sections("speed", self.speed_starts_m, self.speed_limits_mps)
        if any(v <= 0.0 for v in self.speed_limits_mps):
            raise ValueError("speed limits must be positive")
        _check_sections("grade", self.grade_starts_m, self.grades_pct)
        self._check_stations()
        self._check_signals()
        self._check_curves()
        starts = dict(zip(self.internal_edges, self.internal_start_m, strict=True))
        starts.update(zip(self.edges, self.edge_start_m, strict=True))
        object.__setattr__(self, "_start_by_edge_m", starts)
        object.__setattr__(self, "_stop_pos_m", tuple(s.stop_pos_m for s in self.stations))
        curve_starts_m = tuple(c.start_m for c in self.curvature_sections)
        object.__setattr__(self, "_curve_starts_m", curve_starts_m)

    def _check_stations(self) -> None:
        stops = [s.stop_pos_m for s in self.stations]
        if any(b < a for a, b in pairwise(stops)):
            raise ValueError("stations must be in running order")
        for s in self.stations:
            if s.platform_start_m < 0.0 or s.stop_pos_m > self.length_m:
                raise ValueError(f"station {s.station_id} lies outside the route")

    def _check_signals(self) -> None:
        signals_m = self.signal_positions_m
        if any(b <= a for a, b in pairwise(signals_m)):
            raise ValueError("signal positions must be strictly increasing (running order)")
        if not all(0.0 <= s <= self.length_m for s in signals_m):  # also rejects NaN
            raise ValueError("signal positions must lie within [0, length_m]")

    def _check_curves(self) -> None:
        curves = self.curvature_sections
        if any(b.start_m < a.end_m for a, b in pairwise(curves)):
            raise ValueError("curvature sections must be in running order and not overlap")
        if curves and not (curves[0].start_m >= 0.0 and curves[-1].end_m <= self.length_m):
            raise ValueError("curvature sections must lie within [0, length_m]")

    def route_position_m(self, edge_id: str, lane_pos_m: float) -> float:
        """Route position of a point at ``lane_pos_m`` on ``edge_id`` (route or internal edge).

        A lane id ("edge_0") is not an edge id; pass ``vehicle.getRoadID``. Raises KeyError for
        an edge off this route.
        """
        return self._start_by_edge_m[edge_id] + lane_pos_m

    def speed_limit_mps(self, pos_m: float) -> float:
        """Speed limit of the section containing ``pos_m`` (first/last section beyond the ends)."""
        return self.speed_limits_mps[_section_index(self.speed_starts_m, pos_m)]

    def grade_pct(self, pos_m: float) -> float:
        """Grade in percent (+ uphill in the running direction) of the section at ``pos_m``."""
        return self.grades_pct[_section_index(self.grade_starts_m, pos_m)]

    def speed_limit_changes_after(self, pos_m: float) -> tuple[tuple[float, float], ...]:
        """``(start_m, limit_mps)`` of every speed section starting strictly ahead of ``pos_m``."""
        i = bisect_right(self.speed_starts_m, pos_m)
        return tuple(zip(self.speed_starts_m[i:], self.speed_limits_mps[i:], strict=True))

    def curve_at(self, pos_m: float) -> CurveSection | None:
        """The curve holding ``pos_m`` (start inclusive, end exclusive), None on tangent track."""
        i = bisect_right(self._curve_starts_m, pos_m) - 1
        curve = self.curvature_sections[i] if i >= 0 else None
        return curve if curve is not None and pos_m < curve.end_m else None

    def curvature_deg_per_100ft(self, pos_m: float) -> float:
        """Degree of curvature at ``pos_m`` (TTCI PBEA v3.3 F3.4.2); 0 on tangent track."""
        curve = self.curve_at(pos_m)
        return 0.0 if curve is None else curve.curvature_deg_per_100ft

    def average_curvature_deg_per_100ft(self, rear_m: float, front_m: float) -> float:
        """Mean degree of curvature between two positions, TTCI PBEA v3.3 F3.4.2.

        Crv_AVG = sum |heading change| / L_TRAIN * 100 ft: each curve counts by its overlap.
        """
        if front_m <= rear_m:
            return self.curvature_deg_per_100ft(front_m)
        total = sum(
            max(0.0, min(c.end_m, front_m) - max(c.start_m, rear_m)) * c.curvature_deg_per_100ft
            for c in self.curvature_sections
        )
        return total / (front_m - rear_m)

    def average_grade_pct(self, rear_m: float, front_m: float) -> float:
        """Mean grade between two positions, TTCI PBEA v3.3 F3.4.1: %Grd_AVG = (Elev_HE -
        Elev_TE) / L_TRAIN * 100, each grade section counting by its overlap (the first and
        last sections reach beyond the route's ends, as ``grade_pct``)."""
        if front_m <= rear_m:
            return self.grade_pct(front_m)
        ends_m = (*self.grade_starts_m[1:], math.inf)
        total = sum(
            max(0.0, min(end_m, front_m) - max(start_m if k else -math.inf, rear_m)) * grade
            for k, (start_m, end_m, grade) in enumerate(
                zip(self.grade_starts_m, ends_m, self.grades_pct, strict=True))
        )
        return total / (front_m - rear_m)

    def stations_after(self, pos_m: float) -> tuple[Station, ...]:
        """Stations whose stop position is at or ahead of ``pos_m``, in running order."""
        i = bisect_left(self._stop_pos_m, pos_m)
        return self.stations[i:]


def _section_index(starts_m: Sequence[float], pos_m: float) -> int:
    """Index of the piecewise-constant section containing ``pos_m``, clamped to the ends."""
    return max(bisect_right(starts_m, pos_m) - 1, 0)
