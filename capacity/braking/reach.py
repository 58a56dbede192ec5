"""How far ahead a train must hold its track: the distance its on-board model needs to a limit.

An on-board model (capacity.braking.onboard.AuthorityModel) turns the distance left to a limit
into a permitted speed.  Its *reach* at a speed is the inverse: the shortest distance to a limit
at which the model still permits that speed, i.e. where the train must know the track is clear.
The interlocking (traci_control.route_authority) holds every train's route that far ahead of
its front, so a limit it finds beyond that point never asks the train to brake harder than its
own model does.

The reach is tabulated once per train type on a grid of speeds up to the top speed, each entry
found by bisection on the (monotone) permitted speed; a lookup takes the entry of the next grid
speed at or above the asked one (never shorter than the model's own distance, the reach being
non-decreasing in speed).  The grid is fine enough for that to cost little: 400 speeds, so at
22 m/s with 0.39 m/s^2 (1.5 x a 50 mph MAS on top) an entry is at most 5 m longer than the
model's reach.  A chord between coarser grid speeds would not be safe: the reach of a model
with a stop tolerance, or of a tabulated SBD, is not convex everywhere (tests/test_reach.py).

>>> from capacity.braking.onboard import ServiceBrakingModel
>>> table = ReachTable.of(ServiceBrakingModel(1.0, 1.0), top_mps=20.0)
>>> round(table.reach_m(20.0), 1)  # v**2 + 2 b dt v = 2 b d: d = 200 + 20
220.0
>>> table.reach_m(0.0) <= table.reach_m(5.0) <= table.reach_m(20.0)
True
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_left
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from capacity.braking.onboard import AuthorityModel

GRID_POINTS: Final = 400
_BISECTIONS: Final = 60
_FAR_M: Final = 1.0e6  # no train needs more than 1000 km to stop


def model_reach_m(model: AuthorityModel, speed_mps: float) -> float:
    """The shortest distance to a limit at which ``model`` permits ``speed_mps`` (bisection);
    above the highest speed the model ever permits (a table's top), the reach of that one."""
    speed_mps = min(speed_mps, model.permitted_speed_mps(_FAR_M))
    lo_m, hi_m = 0.0, _FAR_M
    for _ in range(_BISECTIONS):
        mid_m = 0.5 * (lo_m + hi_m)
        if model.permitted_speed_mps(mid_m) >= speed_mps:
            hi_m = mid_m
        else:
            lo_m = mid_m
    return hi_m


@dataclass(frozen=True, slots=True)
class ReachTable:
    """The reach of one on-board model at grid speeds ``speeds_mps`` (ascending)."""

    speeds_mps: tuple[float, ...]
    reaches_m: tuple[float, ...]

    @classmethod
    def of(cls, model: AuthorityModel, top_mps: float, scale: float = 1.0) -> ReachTable:
        """Tabulate ``model`` up to ``top_mps``; ``scale`` > 1 lengthens every reach."""
        if not (math.isfinite(top_mps) and top_mps > 0.0 and scale >= 1.0):
            raise ValueError(f"need top_mps > 0 and scale >= 1, got {top_mps}, {scale}")
        speeds = tuple(top_mps * k / (GRID_POINTS - 1) for k in range(GRID_POINTS))
        return cls(speeds, tuple(scale * model_reach_m(model, v) for v in speeds))

    @classmethod
    def of_distances(cls, distance_m: Callable[[float], float], top_mps: float,
                     points: int = GRID_POINTS) -> ReachTable:
        """Tabulate a stopping distance given as a function of speed (non-decreasing)."""
        speeds = tuple(top_mps * k / (points - 1) for k in range(points))
        reaches = tuple(itertools.accumulate((distance_m(v) for v in speeds), max))
        return cls(speeds, reaches)

    def reach_m(self, speed_mps: float) -> float:
        """The reach at ``speed_mps`` (the grid entry at or above it; the top one beyond)."""
        k = min(bisect_left(self.speeds_mps, speed_mps), len(self.speeds_mps) - 1)
        return self.reaches_m[k]
