"""Corridor geometry by chainage: section lists, the plan of curves, the profile of gradients.

A *section* is ``(start_m, end_m, value)`` over chainage; a list of them is in chainage order,
non-overlapping (touching is allowed) and inside ``[0, line_length_m]``.

Plan. Chainage is the length along the track. The reference line is the "up" track: straight
along +x from (0, 0) at chainage 0, turning through each curve section on a circular arc of its
radius (> 0 bends left seen in the up direction, < 0 right), straight again after it. Every
geometric position is a function of chainage, so an arc of length L still covers L of chainage
and everything beyond a curve moves (x is chainage only up to the first curve). The "down"
track is the reference line offset ``track_spacing_m`` to the left: on a curve it is an arc of
radius R - spacing (left curve) or |R| + spacing, shorter or longer than the chainage it spans;
``networks.lrt`` gives such edges an explicit ``length`` so both tracks keep chainage lengths.

Profile. Gradient sections become elevation points: z = 0 at the first section's start, rising
``grade_pct / 100`` per metre of chainage inside a section, level between and beyond them.

>>> gradient_profile_m(((100.0, 200.0, 2.0), (200.0, 300.0, -1.0)))
((100.0, 0.0), (200.0, 2.0), (300.0, 1.0))
>>> x, y, heading = Alignment(((0.0, 100.0 * math.pi, 200.0),)).pose(100.0 * math.pi)
>>> round(x, 9), round(y, 9), round(math.degrees(heading), 9)  # a quarter circle, R 200 m
(200.0, 200.0, 90.0)
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Final

__all__ = [
    "ARC_STEP_M",
    "CHAINAGE_TOL_M",
    "MAX_CHORD_ANGLE_RAD",
    "Alignment",
    "Section",
    "check_sections",
    "gradient_profile_m",
    "section_value",
]

Section = tuple[float, float, float]  # (start_m, end_m, value) over chainage

ARC_STEP_M: Final = 10.0  # longest chord of an arc's shape
MAX_CHORD_ANGLE_RAD: Final = math.radians(1.0)  # and at most 1 degree of turn per chord
CHAINAGE_TOL_M: Final = 1e-6


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def check_sections(name: str, sections: Sequence[Section], line_length_m: float) -> None:
    """Each section is 3 finite numbers, 0 <= start < end <= line length, in order, no overlap.

    >>> check_sections("curves", ((0.0, 10.0, 500.0), (5.0, 20.0, 300.0)), 100.0)
    Traceback (most recent call last):
    ...
    ValueError: curves: section (5.0, 20.0, 300.0) overlaps the one before it
    """
    for s in sections:
        _require(len(s) == 3, f"{name}: each section is (start_m, end_m, value), got {s!r}")
        _require(all(math.isfinite(v) for v in s), f"{name}: section {s!r} is not finite")
        start_m, end_m, _ = s
        _require(start_m < end_m, f"{name}: section {s!r} must have start_m < end_m")
        _require(
            start_m >= 0.0 and end_m <= line_length_m + CHAINAGE_TOL_M,
            f"{name}: section {s!r} lies outside the line [0, {line_length_m}] m",
        )
    for a, b in pairwise(sections):
        _require(b[0] >= a[0], f"{name}: sections must be in chainage order")
        _require(b[0] >= a[1] - CHAINAGE_TOL_M, f"{name}: section {b!r} overlaps the one before it")


def section_value(sections: Sequence[Section], chainage_m: float) -> float | None:
    """Value of the section holding ``chainage_m`` (start inclusive, end exclusive), else None."""
    for start_m, end_m, value in sections:
        if start_m <= chainage_m < end_m:
            return value
    return None


def gradient_profile_m(gradients: Sequence[Section]) -> tuple[tuple[float, float], ...]:
    """``(chainage_m, elevation_m)`` points of gradient sections (see the module docstring)."""
    points: list[tuple[float, float]] = []
    z_m = 0.0
    for start_m, end_m, grade_pct in gradients:
        if not points or start_m > points[-1][0] + CHAINAGE_TOL_M:
            points.append((start_m, z_m))
        z_m += grade_pct / 100.0 * (end_m - start_m)
        points.append((end_m, z_m))
    return tuple(points)


@dataclass(frozen=True, slots=True)
class _Pose:
    """Position and heading of the reference line where a straight or an arc begins."""

    chainage_m: float
    x_m: float
    y_m: float
    heading_rad: float
    radius_m: float | None  # the arc beginning here; None: a straight


def _advance(pose: _Pose, length_m: float) -> tuple[float, float, float]:
    """(x, y, heading) ``length_m`` of chainage further along the element starting at ``pose``."""
    h0, r = pose.heading_rad, pose.radius_m
    if r is None:
        return pose.x_m + length_m * math.cos(h0), pose.y_m + length_m * math.sin(h0), h0
    h = h0 + length_m / r
    return (
        pose.x_m + r * (math.sin(h) - math.sin(h0)),
        pose.y_m - r * (math.cos(h) - math.cos(h0)),
        h,
    )


def _poses(curves: Sequence[Section]) -> tuple[_Pose, ...]:
    poses = [_Pose(0.0, 0.0, 0.0, 0.0, None)]
    for start_m, end_m, radius_m in curves:
        for at_m, r in ((start_m, radius_m), (end_m, None)):
            last = poses[-1]
            x, y, h = _advance(last, at_m - last.chainage_m)
            poses.append(_Pose(at_m, x, y, h, r))
    return tuple(poses)


@dataclass(frozen=True, slots=True)
class Alignment:
    """Plan of a corridor's reference line from its curve sections (see the module docstring)."""

    curves: tuple[Section, ...] = ()
    _poses: tuple[_Pose, ...] = field(init=False, repr=False, compare=False)
    _starts_m: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _require(all(r != 0.0 for _, _, r in self.curves), "a curve radius must not be 0")
        poses = _poses(self.curves)
        object.__setattr__(self, "_poses", poses)
        object.__setattr__(self, "_starts_m", tuple(p.chainage_m for p in poses))

    def pose(self, chainage_m: float) -> tuple[float, float, float]:
        """(x, y, heading) of the reference line at a chainage (straight before chainage 0)."""
        pose = self._poses[max(bisect_right(self._starts_m, chainage_m) - 1, 0)]
        return _advance(pose, chainage_m - pose.chainage_m)

    def point_m(self, chainage_m: float, offset_m: float = 0.0) -> tuple[float, float]:
        """Plan position ``offset_m`` to the left of the reference line at a chainage."""
        x, y, h = self.pose(chainage_m)
        return x - offset_m * math.sin(h), y + offset_m * math.cos(h)

    def curve_bounds_m(self) -> tuple[float, ...]:
        """Chainages where a curve begins or ends."""
        return tuple(c for start_m, end_m, _ in self.curves for c in (start_m, end_m))

    def arc_points_m(self, from_m: float, to_m: float) -> tuple[float, ...]:
        """Chainages strictly between two chainages that an edge's shape needs on a curve.

        The span must not cross a curve end (``networks.lrt`` splits edges there). Chords are
        at most ``ARC_STEP_M`` long and turn at most ``MAX_CHORD_ANGLE_RAD``.
        """
        lo, hi = sorted((from_m, to_m))
        radius_m = section_value(self.curves, (lo + hi) / 2.0)
        if radius_m is None:
            return ()
        step_m = min(ARC_STEP_M, abs(radius_m) * MAX_CHORD_ANGLE_RAD)
        n = math.ceil((hi - lo) / step_m - 1e-9)
        inner = [lo + (hi - lo) * k / n for k in range(1, n)]
        return tuple(inner if to_m > from_m else reversed(inner))


def distinct_chainages_m(chainages_m: Sequence[float]) -> list[float]:
    """Sorted, one of each group within ``CHAINAGE_TOL_M``."""
    kept: list[float] = []
    for c in sorted(chainages_m):
        if not kept or c - kept[-1] > CHAINAGE_TOL_M:
            kept.append(c)
    return kept
