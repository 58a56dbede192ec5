"""The most a train's traction lets it speed up in a step (docs/models/traction.md).

SUMO's Krauss vType caps acceleration at one constant, its ``accel`` (the train's maximum
acceleration).  The controller commands a speed every step; before SUMO gets it, it is capped
at the speed the train's traction reaches in the step: its speed plus the acceleration of its
tractive-effort curve less its running resistance, on the mean grade and curves under it
(capacity.model.stock.RollingStock.accel_mps2), an explicit Euler step like SUMO's own.  The
cap never exceeds the train's maximum acceleration, so the vType's ``accel`` and everything
that takes the maximum acceleration as an upper bound (the SBD's runaway, the interlocking's
horizon) stay right.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from capacity.model.stock import RollingStock
from capacity.model.track import TrackDatabase
from capacity.model.traction import effective_grade_pct


@dataclass(frozen=True, slots=True)
class TractionLimit:
    """Each train type's traction on each direction's track, for steps of ``dt_s``."""

    tracks: Mapping[str, TrackDatabase]
    stocks: Sequence[RollingStock]  # by train type
    dt_s: float

    def grade_pct(self, direction: str, tail_m: float, front_m: float) -> float:
        """The mean grade under the train with its curves as grade (PBEA F3.4, F3.5.2)."""
        track = self.tracks[direction]
        return effective_grade_pct(track.average_grade_pct(tail_m, front_m),
                                   track.average_curvature_deg_per_100ft(tail_m, front_m))

    def speed_mps(self, train_type: int, direction: str, tail_m: float, front_m: float,
                  speed_mps: float) -> float:
        """The fastest it can run at the end of the step (never below a standstill)."""
        grade_pct = self.grade_pct(direction, tail_m, front_m)
        accel_mps2 = self.stocks[train_type].accel_mps2(speed_mps, grade_pct)
        return max(0.0, speed_mps + accel_mps2 * self.dt_s)
