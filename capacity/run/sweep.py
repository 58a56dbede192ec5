"""A scheme's plan and result in a study: the plans, separations, Appendix C TPH, safety tally.

The runs themselves are driven by capacity.run.engine.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Final

from capacity.analysis.analytic import appendix_c_tph
from capacity.analysis.headway import Probe
from capacity.analysis.scan import ScanResult
from capacity.braking.ieee1698 import sbd_distance_m
from capacity.model.schemes import Separation
from capacity.ptc.driving import penalty_separation_m
from capacity.run.plans import open_rail_mu, sbd_of, scheme_plan, stock_of
from capacity.run.records import RunRecords
from capacity.run.spec import SchemePlan
from capacity.run.statistical_plans import sbd_trains
from capacity.study.schema import Study


@dataclass(slots=True)
class SafetyTally:
    """Safety measured over every run of a scheme (capacity.run.records.Approach)."""

    approaches: int = 0
    overruns: int = 0
    min_margin_m: float = math.inf
    brake_limited_steps: int = 0
    # on-board interventions by counter (capacity.model.schemes.INTERVENTIONS)
    interventions: dict[str, int] = field(default_factory=dict)

    def add(self, records: RunRecords) -> None:
        self.approaches += len(records.approaches)
        self.overruns += records.overruns
        self.min_margin_m = min(self.min_margin_m, records.min_margin_m)
        self.brake_limited_steps += records.brake_limited_steps
        for key, count in records.interventions.items():
            self.interventions[key] = self.interventions.get(key, 0) + count


@dataclass(frozen=True, slots=True)
class SchemeResult:
    plan: SchemePlan
    separation_m: float  # block length (fixed block) or SBD at MAS (moving block)
    unimpeded_s: dict[str, float]
    probes: tuple[Probe, ...]
    min_headway_s: float
    status: str
    tph_analytic: float
    safety: SafetyTally
    scan: ScanResult | None = None  # the scan search's pattern and offsets (None: bisection)
    # the track section trains were held before longest at the minimum headway
    # (capacity.run.records.RunRecords.bottleneck; "" without a passing headway)
    bottleneck: str = ""
    routes: int = 1  # the routes (directions, services) that each run a train every headway
    # with a terminal: the trains it takes to run the pattern at the minimum headway
    # (capacity.run.records.RunRecords.fleet_size; 0: no terminal, or no run to tell)
    fleet_size: int = 0

    @property
    def tph(self) -> float:
        return 3600.0 / self.min_headway_s


def analytic_tph(study: Study, plan: SchemePlan) -> float:
    """Appendix C, TPH = 3600 v / (L_train + D_b), at the MAS (Thurston 2012).

    D_b is the separation the scheme needs at line speed on plain track: the worst-case SBD
    (plus margin) for moving block; for fixed block one block plus the service braking
    distance (the follower must see the block ahead clear when it would start to brake).
    """
    mas_mps = study.network.mas_mps
    stock = stock_of(study)
    d_b = separation_m(study, plan)
    if plan.kind.moving_block:
        d_b += plan.margin_m
    else:
        d_b += mas_mps**2 / (2.0 * stock.service_decel_mps2)
    return float(appendix_c_tph(mas_mps, stock.length_m, d_b))


def separation_m(study: Study, plan: SchemePlan) -> float:
    """SBD at the MAS (moving block) or the (mean) block length (fixed block).

    The statistical and adhesion SBDs are the study train's on-board tables' values at the MAS
    (as the worst-case SBD is the study train's), the adhesion one for open rail (no zone) in
    the scheme's weather once any rain has set in.
    """
    return _SEPARATION_M[plan.kind.separation](study, plan, study.network.mas_mps)


def _statistical_m(study: Study, plan: SchemePlan, mas_mps: float) -> float:
    table = plan.sbd_table
    if table is None:
        raise ValueError(f"{plan.label}: a statistical plan without its SBD table")
    return table.distance_at_m(mas_mps)


def _adhesion_m(study: Study, plan: SchemePlan, mas_mps: float) -> float:
    if plan.adhesion_tables is None:
        raise ValueError(f"{plan.label}: an adhesion plan without its SBD tables")
    return plan.adhesion_tables.for_mu(open_rail_mu(study, plan)).distance_at_m(mas_mps)


def _etcs_m(study: Study, plan: SchemePlan, mas_mps: float) -> float:
    return max(s.etcs.braking_distance_m(mas_mps) for s in study.train_types() if s.etcs)


_SEPARATION_M: Final[dict[Separation, Callable[[Study, SchemePlan, float], float]]] = {
    Separation.BLOCKS: lambda _study, plan, _v: plan.block_length_m or _mean_block_m(plan),
    Separation.WORST_CASE_SBD: lambda study, _plan, v: float(sbd_distance_m(v, sbd_of(study))),
    Separation.STATISTICAL_SBD: _statistical_m,
    Separation.ADHESION_SBD: _adhesion_m,
    Separation.PTC: lambda study, _plan, v: max(penalty_separation_m(s, v)
                                                for s in study.train_types()),
    Separation.ETCS: _etcs_m,
}


def _mean_block_m(plan: SchemePlan) -> float:
    positions = plan.signal_positions_m or (0.0, 1.0)
    return (positions[-1] - positions[0]) / max(len(positions) - 1, 1)


def plans_of(study: Study) -> list[SchemePlan]:
    sbd = sbd_of(study)
    mas, dt, stock = study.network.mas_mps, study.simulation.step_length_s, stock_of(study)
    trains = sbd_trains(study)
    return [scheme_plan(s, sbd, mas, dt, stock, trains) for s in study.schemes]
