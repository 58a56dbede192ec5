"""Minimum headway by sweeping the scheduled headway: coarse sweep, then bisection.

A headway *passes* when no train's run time exceeds the unimpeded run time of its
direction by more than ``tolerance`` (fraction).  The search assumes that passing is
monotone in the headway (longer headways never add delay), finds the smallest passing
point of the coarse grid, widens the grid downwards (halving) or upwards (doubling) if
needed, and bisects the failing/passing bracket down to ``resolution_s``.

With N trains per direction and a shortfall of dh below the true knee, the last train is late by
about (N-1)*dh; the sweep therefore reports a headway up to ``tolerance * run_time / (N - 1)``
below the sustainable one (docs/models/signalling.md, "Measurement").

Where passing is not monotone (directions sharing track) the scan of capacity.analysis.scan
stands in for :class:`HeadwaySearch`; the engine drives either through :class:`Search`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import pandas as pd

MAX_WIDENINGS = 4


class Trial(NamedTuple):
    """One run a search asks for: the headway, and the offset of the directions after the
    first (capacity.run.spec.Timetable.offset_s; 0 for the bisection)."""

    headway_s: float
    offset_s: float = 0.0


@dataclass(frozen=True, slots=True)
class Probe:
    headway_s: float
    max_run_time_s: float
    max_excess: float
    passed: bool
    offset_s: float = 0.0

    @property
    def trial(self) -> Trial:
        return Trial(self.headway_s, self.offset_s)


class Search(Protocol):
    """What the sweep engine (capacity.run.engine) asks of a headway search."""

    @property
    def probe_list(self) -> tuple[Probe, ...]: ...
    def trials(self) -> tuple[Trial, ...]: ...
    def record(self, probe: Probe) -> None: ...
    @property
    def status(self) -> str: ...
    @property
    def min_headway_s(self) -> float: ...
    @property
    def best_offset_s(self) -> float: ...


def judge(headway_s: float, run_times: pd.DataFrame, unimpeded_s: Mapping[str, float],
          tolerance: float, offset_s: float = 0.0) -> Probe:
    """Compare every train's run time with the unimpeded run time of its direction."""
    reference = run_times["direction"].map(unimpeded_s)
    if reference.isna().any():
        raise ValueError(f"no unimpeded run time for {set(run_times['direction'])}")
    excess = (run_times["run_time_s"] - reference) / reference  # exact at the boundary
    worst = float(excess.max())
    return Probe(headway_s, float(run_times["run_time_s"].max()), worst,
                 bool(worst <= tolerance), offset_s)


@dataclass(slots=True)
class HeadwaySearch:
    """State of one scheme's search; ``pending()`` says what to simulate next."""

    coarse_s: tuple[float, ...]
    resolution_s: float
    probes: dict[float, Probe] = field(default_factory=dict)
    _widenings: int = 0

    def pending(self) -> tuple[float, ...]:
        """Headways still to simulate; empty when the search has finished."""
        missing = tuple(h for h in self.coarse_s if h not in self.probes)
        if missing:
            return missing
        fail_s, pass_s = self.bracket()
        if pass_s is None:
            return self._widen(2.0 * max(self.probes))
        if fail_s is None:
            return self._widen(0.5 * min(self.probes))
        if pass_s - fail_s <= self.resolution_s:
            return ()
        return (self._midpoint(fail_s, pass_s),)

    def trials(self) -> tuple[Trial, ...]:
        """``pending()`` as the engine asks for runs: every one at offset 0."""
        return tuple(Trial(h) for h in self.pending())

    def record(self, probe: Probe) -> None:
        self.probes[probe.headway_s] = probe

    @property
    def probe_list(self) -> tuple[Probe, ...]:
        """Every probe, by headway."""
        return tuple(sorted(self.probes.values(), key=lambda p: p.headway_s))

    @property
    def best_offset_s(self) -> float:
        """The bisection runs every direction on the same clock: offset 0."""
        return 0.0

    def bracket(self) -> tuple[float | None, float | None]:
        """Largest failing headway below the smallest passing one (None where absent)."""
        passing = [h for h, p in self.probes.items() if p.passed]
        pass_s = min(passing) if passing else None
        failing = [h for h, p in self.probes.items()
                   if not p.passed and (pass_s is None or h < pass_s)]
        return (max(failing) if failing else None), pass_s

    @property
    def status(self) -> str:
        """``ok``, ``no passing headway`` or ``passes at every probed headway``."""
        fail_s, pass_s = self.bracket()
        if pass_s is None:
            return "no passing headway"
        return "ok" if fail_s is not None else "passes at every probed headway"

    @property
    def min_headway_s(self) -> float:
        """The smallest passing headway (an upper bound unless ``status`` is ``ok``)."""
        pass_s = self.bracket()[1]
        return math.nan if pass_s is None else pass_s

    def _widen(self, headway_s: float) -> tuple[float, ...]:
        if self._widenings >= MAX_WIDENINGS or headway_s < self.resolution_s:
            return ()
        self._widenings += 1
        return (self._on_grid(headway_s),)

    def _midpoint(self, fail_s: float, pass_s: float) -> float:
        mid = self._on_grid(0.5 * (fail_s + pass_s))
        return mid if fail_s < mid < pass_s else fail_s + self.resolution_s

    def _on_grid(self, headway_s: float) -> float:
        return round(headway_s / self.resolution_s) * self.resolution_s
