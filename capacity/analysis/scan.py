"""Minimum headway where passing is not monotone in the headway: a scan of headways x offsets.

On shared single track (or any line where trains of opposite directions meet) where they meet
moves with the headway and with the *offset* between the two directions' departures, so a
headway can pass, a longer one fail and a longer one pass again (docs/models/headway-search.md;
measured with plain SUMO on an S-Bahn net: passes at 406-706 s, fails at 707-1198 s, passes
above).  The bisection of capacity.analysis.headway would then stop in whichever window it
happened to bracket.  The scan instead simulates every headway h of a grid at every offset
fraction f of ``offsets_frac`` (the second direction departs f * h after the first).

The rule (:data:`RULE`):

* a headway *passes* when at least one offset passes (the timetable planner may choose the
  offset); its *best offset* is the passing one with the smallest worst delay;
* the reported minimum headway is the smallest grid headway from which every larger grid
  headway passes (the *stable region*);
* the smallest passing headway overall is reported too when it lies below the stable region
  (an *isolated window*), with the pass/fail pattern of the grid (:func:`pattern_text`);
* refinement: between the last failing grid headway and the stable region's first one the
  search bisects down to ``resolution_s``, at the best offset *fraction* of that first
  headway only (another offset might pass lower: the refined answer is an upper bound).

With one direction the offset shifts nothing; the caller passes ``offsets_frac=(0.0,)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import groupby
from typing import Final

from capacity.analysis.headway import Probe, Trial

RULE: Final = ("a headway passes when at least one offset passes; minimum = smallest scanned "
               "headway from which every larger one passes (stable region), refined by "
               "bisection at its best offset")
FRACTION_DIGITS: Final = 9


@dataclass(frozen=True, slots=True)
class ScanResult:
    """What a finished scan reports beside the minimum headway (capacity.run.tables)."""

    grid_s: tuple[float, ...]  # the scanned headways (the others are the refinement's)
    offsets_frac: tuple[float, ...]
    best_offset_s: float  # at the reported minimum headway (NaN without one)
    best_offset_frac: float
    stable_from_s: float  # the first grid headway of the stable region (NaN: none)
    isolated_min_headway_s: float  # smallest passing headway below the stable region, or NaN
    pattern: str  # the grid's pass/fail runs, "fail 60-390 s, pass 420-690 s, ..."
    probes: tuple[Probe, ...]  # every simulated (headway, offset), by headway then offset
    rule: str = RULE


@dataclass(slots=True)
class ScanSearch:
    """State of one scheme's scan; ``trials()`` says what to simulate next."""

    headways_s: tuple[float, ...]
    offsets_frac: tuple[float, ...]
    resolution_s: float
    probes: dict[Trial, Probe] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.headways_s) < 2 or list(self.headways_s) != sorted(set(self.headways_s)):
            raise ValueError(f"scan headways must be two or more, increasing: {self.headways_s}")
        if not self.offsets_frac or not all(0.0 <= f < 1.0 for f in self.offsets_frac):
            raise ValueError(f"offsets are fractions of the headway in [0, 1): "
                             f"{self.offsets_frac}")

    def trials(self) -> tuple[Trial, ...]:
        """Runs still to simulate: the grid, then the refinement; empty when finished."""
        missing = tuple(t for t in self._grid() if t not in self.probes)
        return missing or self._refinement()

    def pending(self) -> tuple[Trial, ...]:
        return self.trials()

    def record(self, probe: Probe) -> None:
        self.probes[probe.trial] = probe

    @property
    def probe_list(self) -> tuple[Probe, ...]:
        """Every probe, by headway then offset."""
        return tuple(sorted(self.probes.values(), key=lambda p: (p.headway_s, p.offset_s)))

    def passes(self, headway_s: float) -> bool:
        """Whether any offset simulated at this headway passed."""
        return any(p.passed for p in self._at(headway_s))

    def best(self, headway_s: float) -> Probe | None:
        """The headway's probe with the smallest worst delay, a passing one if any passes
        (ties: the smallest offset); None before any finished."""
        probes = sorted(self._at(headway_s), key=lambda p: (not p.passed, p.max_excess,
                                                            p.offset_s))
        return probes[0] if probes else None

    def best_probes(self) -> tuple[Probe, ...]:
        """One probe per simulated headway, its best (the points of the run-time chart)."""
        heads = sorted({t.headway_s for t in self.probes})
        return tuple(b for h in heads if (b := self.best(h)) is not None)

    def stable_index(self) -> int | None:
        """Index of the grid headway from which every larger one passes; None if the largest
        fails."""
        index = None
        for i in range(len(self.headways_s) - 1, -1, -1):
            if not self.passes(self.headways_s[i]):
                break
            index = i
        return index

    @property
    def status(self) -> str:
        """``ok``, ``passes at every probed headway``, ``no passing headway`` or ``no stable
        region``; an isolated window is named after it."""
        index = self.stable_index()
        if not any(p.passed for p in self.probes.values()):
            return "no passing headway"
        if index is None:
            text = "no stable region: fails at the largest scanned headway"
        else:
            text = "ok" if index > 0 else "passes at every probed headway"
        isolated_s = self.isolated_min_headway_s
        return text if math.isnan(isolated_s) else f"{text}, isolated window at {isolated_s:g} s"

    @property
    def min_headway_s(self) -> float:
        """The stable region's lower edge, refined; NaN without a stable region."""
        bracket = self._bracket()
        if bracket is None:
            index = self.stable_index()
            return math.nan if index is None else self.headways_s[index]
        return bracket[1]

    @property
    def best_offset_s(self) -> float:
        """The offset of the reported minimum headway (its report run uses it)."""
        best = self._best_at_minimum()
        return math.nan if best is None else best.offset_s

    @property
    def isolated_min_headway_s(self) -> float:
        """The smallest passing grid headway when it lies below the stable region, else NaN."""
        index = self.stable_index()
        edge_s = math.inf if index is None else self.headways_s[index]
        below = [h for h in self.headways_s if h < edge_s and self.passes(h)]
        return min(below) if below else math.nan

    def result(self) -> ScanResult:
        best = self._best_at_minimum()
        index = self.stable_index()
        return ScanResult(
            self.headways_s,
            self.offsets_frac,
            math.nan if best is None else best.offset_s,
            math.nan if best is None else _fraction(best),
            math.nan if index is None else self.headways_s[index],
            self.isolated_min_headway_s,
            pattern_text([(h, self.passes(h)) for h in self.headways_s
                          if self._at(h)]),
            self.probe_list,
        )

    def _grid(self) -> tuple[Trial, ...]:
        return tuple(Trial(h, f * h) for h in self.headways_s for f in self.offsets_frac)

    def _at(self, headway_s: float) -> list[Probe]:
        return [p for t, p in self.probes.items() if t.headway_s == headway_s]

    def _best_at_minimum(self) -> Probe | None:
        h = self.min_headway_s
        return None if math.isnan(h) else self.best(h)

    def _bracket(self) -> tuple[float, float] | None:
        """The refined (failing, passing) edge of the stable region; None without one below
        its first grid headway."""
        index = self.stable_index()
        if index is None or index == 0 or any(t not in self.probes for t in self._grid()):
            return None
        fail_s, pass_s = self.headways_s[index - 1], self.headways_s[index]
        refined = [p for p in self.probes.values() if fail_s < p.headway_s < pass_s]
        pass_s = min([pass_s, *(p.headway_s for p in refined if p.passed)])
        fail_s = max([fail_s, *(p.headway_s for p in refined
                                if not p.passed and p.headway_s < pass_s)])
        return fail_s, pass_s

    def _refinement(self) -> tuple[Trial, ...]:
        bracket = self._bracket()
        if bracket is None or bracket[1] - bracket[0] <= self.resolution_s:
            return ()
        first = self.best(self.headways_s[self.stable_index() or 0])
        fraction = 0.0 if first is None else _fraction(first)
        fail_s, pass_s = bracket
        mid = round(0.5 * (fail_s + pass_s) / self.resolution_s) * self.resolution_s
        h = mid if fail_s < mid < pass_s else fail_s + self.resolution_s
        return (Trial(h, fraction * h),)


def _fraction(probe: Probe) -> float:
    """The probe's offset as a fraction of its headway (f * h / h rounded back to f)."""
    return round(probe.offset_s / probe.headway_s, FRACTION_DIGITS)


def pattern_text(verdicts: list[tuple[float, bool]]) -> str:
    """The grid's verdicts as runs of equal ones.

    >>> pattern_text([(60.0, False), (90.0, True), (120.0, True), (150.0, False)])
    'fail 60 s, pass 90-120 s, fail 150 s'
    """
    runs = []
    for passed, group in groupby(verdicts, key=lambda v: v[1]):
        heads = [h for h, _ in group]
        span = f"{heads[0]:g}" if len(heads) == 1 else f"{heads[0]:g}-{heads[-1]:g}"
        runs.append(f"{'pass' if passed else 'fail'} {span} s")
    return ", ".join(runs)
