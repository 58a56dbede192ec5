"""The statistical and adhesion schemes' SBDs, each train type's own (Thurston 2012 ch. 5-7).

A ``moving-block-statistical`` or ``moving-block-adhesion`` scheme reads an SBD CONFIG
(capacity.study.sbd_config); every train type of the study makes it its own
(capacity.study.statistical_sources: its braking rate and runaway acceleration, the study's
overrides, the CONFIG's values borrowed only where the train has none) and gets its own on-board
tables (capacity.braking.sbd_table).  The study's train (``[rolling_stock]``) has its tables in
``SchemePlan.sbd_table`` / ``adhesion_tables``, as before mixes; a mix's types theirs in
``mix_sbd_tables`` / ``mix_adhesion_tables``.  Here too are what ``validate`` and ``run`` warn
of: an SBD taking another train's values, braking at a nominal emergency rate, or (a
generated line) longer at the MAS than the station spacing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

from capacity.adhesion.map import MapRules
from capacity.braking.sbd_table import adhesion_tables, sbd_curve_m, statistical_table, with_step
from capacity.braking.statistical import StatisticalSbdModel
from capacity.core.errors import StudyError
from capacity.model.schemes import SchemeKind
from capacity.model.stock import RollingStock
from capacity.run.spec import SchemePlan
from capacity.study.sbd_config import SbdStudy, load_sbd_study
from capacity.study.sbd_sources import TrainSbd, train_sbd
from capacity.study.schema import Study
from capacity.study.schemes import (
    MovingBlockAdhesionConfig,
    MovingBlockStatisticalConfig,
    scheme_label,
)
from capacity.study.statistical_sources import StatisticalSbd, statistical_sbd
from capacity.study.stock import stock_from_config

StatisticalConfig = MovingBlockStatisticalConfig | MovingBlockAdhesionConfig
_T = TypeVar("_T")


@dataclass(frozen=True, slots=True)
class SbdTrain:
    """A train an SBD is made for: its stock, its worst-case SBD and the names it goes by
    (its name in the mix, its library entry)."""

    stock: RollingStock
    worst: TrainSbd
    names: tuple[str, ...]

    @classmethod
    def of_stock(cls, stock: RollingStock) -> SbdTrain:
        """A train with no overrides, known by its own name."""
        return cls(stock, train_sbd(stock), (stock.name,))


@dataclass(frozen=True, slots=True)
class SbdTrains:
    """The study's train (``[rolling_stock]``) and each type of its mix (none: no mix)."""

    study: SbdTrain
    mix: tuple[SbdTrain, ...] = ()

    @property
    def listed(self) -> tuple[SbdTrain, ...]:
        """The trains a study lists: each name of the mix once, or the study's train."""
        first: dict[str, SbdTrain] = {}
        for t in self.mix:
            first.setdefault(t.worst.train, t)
        return tuple(first.values()) or (self.study,)


def sbd_trains(study: Study) -> SbdTrains:
    """The study's trains, each with its worst-case SBD (Study.train_sbds)."""
    rs = study.rolling_stock
    stock = stock_from_config(rs)
    worst = train_sbd(stock, study.sbd.overrides(), rs.sbd.overrides() if rs.sbd else None,
                      rs.name)
    own = SbdTrain(stock, worst, (stock.name, rs.name))
    if not (study.timetable.mix or study.timetable.departures):
        return SbdTrains(own)
    mix = zip(study.train_types(), study.train_sbds(), study.train_configs(), strict=True)
    return SbdTrains(own, tuple(SbdTrain(s, w, (s.name, c.name)) for s, w, c in mix))


def statistical_plan(config: StatisticalConfig, trains: SbdTrains, max_speed_mps: float,
                     step_length_s: float) -> SchemePlan:
    """The scheme's plan: each train type's tables up to ``max_speed_mps``, the simulation's
    step added to every reaction time (capacity.braking.sbd_table)."""
    sbd_study, label = load_sbd_study(Path(config.sbd_config)), scheme_label(config)
    models = [_made_for(sbd_study, t, config, label).model for t in (trains.study, *trains.mix)]
    target, kind = sbd_study.target_probability, SchemeKind(config.type)
    if isinstance(config, MovingBlockStatisticalConfig):
        tables = _each(models, lambda m: statistical_table(m, target, max_speed_mps,
                                                           step_length_s))
        return SchemePlan(kind, label, margin_m=config.margin_m, sbd_table=tables[0],
                          mix_sbd_tables=tables[1:], target_probability=target)
    if sbd_study.model.adhesion is None:
        raise StudyError(config.sbd_config, "distributions.braking",
                         "moving-block-adhesion needs an adhesion braking table")
    by_mu = _each(models, lambda m: adhesion_tables(m, target, max_speed_mps, step_length_s))
    return SchemePlan(kind, label, margin_m=config.margin_m, adhesion_tables=by_mu[0],
                      mix_adhesion_tables=by_mu[1:],
                      map_rules=MapRules(config.segment_m, config.confirmations),
                      rain_start_s=config.rain_start_s, target_probability=target)


def _each(models: Sequence[StatisticalSbdModel], build: Callable[[StatisticalSbdModel], _T]
          ) -> tuple[_T, ...]:
    """``build`` of each model, once per distinct model."""
    built: dict[StatisticalSbdModel, _T] = {}
    for m in models:
        if m not in built:
            built[m] = build(m)
    return tuple(built[m] for m in models)


def _made_for(sbd_study: SbdStudy, train: SbdTrain, config: StatisticalConfig,
              sbd: str) -> StatisticalSbd:
    return statistical_sbd(sbd_study, train.stock, train.worst, train.names, sbd,
                           isinstance(config, MovingBlockAdhesionConfig))


def statistical_sbds(study: Study) -> tuple[StatisticalSbd, ...]:
    """Every statistical and adhesion SBD of the study: one per CONFIG and scheme type (named
    by the CONFIG and its schemes' labels), for each train the study lists."""
    groups: dict[tuple[str, str], list[StatisticalConfig]] = {}
    for s in study.schemes:
        if isinstance(s, MovingBlockStatisticalConfig | MovingBlockAdhesionConfig):
            groups.setdefault((s.sbd_config, s.type), []).append(s)
    trains = sbd_trains(study).listed
    sbds = []
    for (path, _kind), configs in groups.items():
        sbd_study = load_sbd_study(Path(path))
        name = f"{sbd_study.name} ({', '.join(scheme_label(c) for c in configs)})"
        sbds += [_made_for(sbd_study, t, configs[0], name) for t in trains]
    return tuple(sbds)


def nominal_braking_warning(train: str, rate_mps2: float) -> str:
    """The warning of an SBD braking at a train's nominal emergency rate."""
    return (f"train {train!r}: its SBD brakes at its nominal emergency rate ({rate_mps2:g} m/s²), "
            "none is given as guaranteed; give guaranteed_decel_mps2")


def statistical_warnings(study: Study) -> list[str]:
    """One line per train and statistical SBD that takes another train's values, brakes at the
    train's nominal emergency rate or (a generated line, no adhesion braking) is longer at the
    MAS than the station spacing."""
    warnings = []
    for s in statistical_sbds(study):
        if s.borrowed:
            warnings.append(f"train {s.train!r}: its statistical SBD {s.sbd} takes "
                            f"{', '.join(s.borrowed)} from another train (the CONFIG's, for "
                            f"{s.config_train!r}, or the LRV's of Thurston 2012 §3.2); give its "
                            f"own in a CONFIG with train = {s.train!r}, or in [sbd]")
        if s.conflicts:
            warnings.append(f"train {s.train!r}: its statistical SBD {s.sbd} takes "
                            f"{', '.join(s.conflicts)} from the CONFIG's parts, which differ from "
                            "the train's own; give the one to use in [sbd]")
        if s.nominal_braking:
            warnings.append(nominal_braking_warning(s.train, s.model.base.brake_rate_mps2))
        warnings += _spacing_warnings(study, s)
    return warnings


def _spacing_warnings(study: Study, s: StatisticalSbd) -> list[str]:
    if study.network.folder is not None or s.model.adhesion is not None:
        return []
    spacing_m, mas_mps = study.network.station_spacing_m, study.network.mas_mps
    model = with_step(s.model, study.simulation.step_length_s)
    sbd_m = float(sbd_curve_m(model, np.array([mas_mps]), s.target_probability)[0])
    if sbd_m <= spacing_m:
        return []
    return [f"train {s.train!r}: its statistical SBD {s.sbd} at the MAS ({sbd_m:.0f} m) is "
            f"longer than the station spacing ({spacing_m:.0f} m)"]
