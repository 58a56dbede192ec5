"""Each train's statistical or adhesion SBD (Thurston 2012 ch. 5-7): an SBD CONFIG made the
train's, and where each of its values came from.

An SBD CONFIG (capacity.study.sbd_config) describes the train it names (``train``); the
shipped ones, Tables 2 and 5, describe Thurston's LRV (§3.2, §5.2: its speed control, its
operators' reactions, the FMEA of its propulsion).  A study's train takes the worst-case values
of its statistical SBD (the parts without a distribution, and the bound of every
distribution) from, each later one winning:

1. §3.2's value, the LRV's -- as its worst-case SBD does (capacity.study.sbd_sources);
2. the CONFIG's ``[parts]`` when the CONFIG is for another train: a *borrowed* default;
3. the train itself: the braking rate (parts H+I: ``guaranteed_decel_mps2``, else the
   emergency rate) and the runaway acceleration (D, E: ``max_accel_mps2``);
4. the CONFIG's ``[parts]`` when the CONFIG is for this train: its own safety case (a value
   that differs from the train's own, step 3, is reported: :attr:`StatisticalSbd.conflicts`);
5. the study's ``[sbd]``, then the train's own ``sbd``.

The distributions (§5.2-5.3) keep the CONFIG's probabilities, and

- a distribution of a *rate* (``runaway`` and ``runaway_mphps``, ``brake_rate_mphps``) is
  read relative to the CONFIG's worst case and scaled with the train's: Figure 26's runaway is
  "full acceleration or no acceleration" of "this particular LRV" (§5.2), another train's full
  acceleration is its own;
- every other one (entry speed, reaction and the other times, overhang, the adhesion braking's
  offsets) keeps the CONFIG's values: for another train they are borrowed;
- no value lies beyond the train's worst case, which bounds it by definition (ch. 5: the
  statistical SBD never exceeds the worst-case one): a longer time is cut to it, a weaker
  rate raised to it.

With adhesion braking (§6.7, ch. 7) parts H+I brake at the adhesion mapped ahead (one table
per value, capacity.braking.sbd_table), at most at the train's emergency rate, and part G at
its fraction of the CONFIG's ``build_up_rate_mphps`` (Table 5's 4.1 mphps, what a dry day's
adhesion allows, §7.1), at most the train's emergency rate; the braking rate of step 3 is then
not used.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Final

from capacity.braking.ieee1698 import Ieee1698Parameters
from capacity.braking.statistical import (
    PARAMETER_FIELDS,
    AdhesionBraking,
    Factor,
    StatisticalSbdModel,
)
from capacity.model.stock import RollingStock
from capacity.study.sbd_config import SbdStudy
from capacity.study.sbd_sources import (
    ACCELERATION,
    EMERGENCY,
    GUARANTEED,
    LRV_DEFAULT,
    PARAMETERS,
    STUDY,
    TRAIN,
    TrainSbd,
)

__all__ = ["BORROWED", "MAPPED_MU", "STOCK_EMERGENCY", "StatisticalSbd", "statistical_sbd"]

BORROWED: Final = "borrowed: "
STOCK_EMERGENCY: Final = "the train: emergency_decel_mps2"
MAPPED_MU: Final = "the adhesion mapped ahead: one table per value (the CONFIG's is not used)"
RAIL: Final = "the rail's, no train's"
#: Distributions read relative to the CONFIG's worst case, scaled with the train's.
SCALED: Final = ("runaway_accel_mps2", "brake_rate_mps2")
_FROM_STOCK: Final = (GUARANTEED, EMERGENCY, ACCELERATION)
_OVERRIDES: Final = (STUDY, TRAIN)


@dataclass(frozen=True, slots=True)
class StatisticalSbd:
    """One train's statistical SBD model (an SBD CONFIG made the train's) and its sources.

    ``sources``: each parameter of ``model.base`` (but the braking rate under adhesion
    braking, which does not use it); ``factor_sources``: each distribution, by parameter;
    ``adhesion_sources``: ``build_up_rate_mps2`` and ``max_decel_mps2`` (adhesion braking).
    """

    train: str
    sbd: str  # what the SBD is listed as: its CONFIG and the schemes that run it
    config_train: str  # the train the CONFIG is for
    model: StatisticalSbdModel
    target_probability: float  # the CONFIG's safety target
    sources: Mapping[str, str]
    factor_sources: Mapping[str, str]
    adhesion_sources: Mapping[str, str]
    conflicts: tuple[str, ...] = ()  # own [parts] values that differ from the train's own

    @property
    def borrowed(self) -> tuple[str, ...]:
        """What the train takes from another train: §3.2's LRV values or another train's
        CONFIG (a distribution is named "<parameter> distribution")."""
        names = [k for k, s in self.sources.items() if _is_borrowed(s)]
        names += [f"{k} distribution" for k, s in self.factor_sources.items() if _is_borrowed(s)]
        return tuple(names + [k for k, s in self.adhesion_sources.items() if _is_borrowed(s)])

    @property
    def nominal_braking(self) -> bool:
        """Whether parts H+I brake at the train's nominal emergency rate (none guaranteed)."""
        return self.sources.get("brake_rate_mps2") == EMERGENCY


def _is_borrowed(source: str) -> bool:
    return source == LRV_DEFAULT or source.startswith(BORROWED)


def statistical_sbd(config: SbdStudy, stock: RollingStock, worst: TrainSbd,
                    names: Collection[str], sbd: str, mapped: bool) -> StatisticalSbd:
    """``config`` made the SBD of the train ``stock`` whose worst-case SBD is ``worst``;
    ``names``: what the train goes by (its name in the mix, its library entry), one of them
    the CONFIG's ``train`` when it is for this train; ``sbd``: what to list it as;
    ``mapped``: the adhesion scheme's, whose tables replace the CONFIG's adhesion."""
    own = config.train in names
    where = f"SBD CONFIG {config.name}"
    tag = f", for {config.train}" if own else f", {config.train}'s"
    prefix = "" if own else BORROWED
    base, sources, conflicts = _base(config, worst, own, f"{prefix}{where}: parts{tag}")
    factors, factor_sources, keys = [], {}, dict(config.factor_keys)
    for f in config.model.factors:
        factor, notes = _train_factor(f, config.model.base, base)
        factors.append(factor)
        factor_sources[f.name] = f"{prefix}{where}: {keys.get(f.name, 'distributions')}{tag}{notes}"
    if "mu" in factor_sources:  # the adhesion of the rail, not a train's
        factor_sources["mu"] = MAPPED_MU if mapped else f"{where}: distributions.braking.mu, {RAIL}"
    adhesion, adhesion_sources = _adhesion(config.model.adhesion, stock,
                                           f"{prefix}{where}: distributions.braking{tag}")
    if adhesion is not None:
        del sources["brake_rate_mps2"]
    model = StatisticalSbdModel(base, tuple(factors), adhesion)
    return StatisticalSbd(worst.train, sbd, config.train, model, config.target_probability,
                          sources, factor_sources, adhesion_sources, conflicts)


def _base(config: SbdStudy, worst: TrainSbd, own: bool, given_source: str
          ) -> tuple[Ieee1698Parameters, dict[str, str], tuple[str, ...]]:
    """The worst-case values: the train's (``worst``) and the CONFIG's [parts], ranked as the
    module docstring says."""
    values = {k: getattr(worst.parameters, k) for k in PARAMETERS}
    sources = dict(worst.sources)
    conflicts = []
    for k in (k for k in PARAMETERS if k in config.parts_given):
        source, given = worst.sources[k], getattr(config.worst_case, k)
        if source in _OVERRIDES or not (own or source == LRV_DEFAULT):
            continue
        if source in _FROM_STOCK and given != values[k]:
            conflicts.append(k)
        values[k], sources[k] = given, given_source
    return Ieee1698Parameters(**values), sources, tuple(conflicts)


def _train_factor(f: Factor, config_base: Ieee1698Parameters, base: Ieee1698Parameters
                  ) -> tuple[Factor, str]:
    """The distribution for the train: a rate scaled with its worst case, every value within
    its worst case; the note says what was done ("" when nothing)."""
    if f.name not in PARAMETER_FIELDS:
        return f, ""
    worst, notes = getattr(base, f.name), ""
    values = f.values
    reference = getattr(config_base, f.name)
    if f.name in SCALED and reference > 0.0 and worst != reference:
        values = tuple(worst if v == reference else v * worst / reference for v in values)
        notes += f", scaled by the train's worst case (x {worst / reference:.4g})"
    bound = max if f.name == "brake_rate_mps2" else min
    within = tuple(bound(v, worst) for v in values)
    if within != values:
        notes += ", cut at the train's worst case"
    if within == f.values:
        return f, notes
    return _merged(f, within), notes


def _merged(f: Factor, values: tuple[float, ...]) -> Factor:
    """``f`` with new values, equal ones merged (weights capped at 1, masses summed)."""
    merged: dict[float, tuple[float, float]] = {}
    for v, w, m in zip(values, f.weights, f.masses, strict=True):
        w0, m0 = merged.get(v, (0.0, 0.0))
        merged[v] = (min(w0 + w, 1.0), m0 + m)
    return Factor(f.name, tuple(merged), tuple(w for w, _ in merged.values()),
                  tuple(m for _, m in merged.values()))


def _adhesion(adhesion: AdhesionBraking | None, stock: RollingStock, given_source: str
              ) -> tuple[AdhesionBraking | None, dict[str, str]]:
    """Adhesion braking within the train's brakes: H+I and G at most its emergency rate."""
    if adhesion is None:
        return None, {}
    emergency = stock.emergency_decel_mps2
    build_up, source = adhesion.build_up_rate_mps2, given_source
    if emergency < build_up:
        build_up = emergency
        source = f"{STOCK_EMERGENCY} (below the CONFIG's {adhesion.build_up_rate_mps2:.4g} m/s²)"
    train_braking = dataclasses.replace(adhesion, build_up_rate_mps2=build_up,
                                        max_decel_mps2=emergency)
    return train_braking, {"build_up_rate_mps2": source, "max_decel_mps2": STOCK_EMERGENCY}
