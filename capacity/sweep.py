"""Run a study: unimpeded runs, then each scheme's headway search, in worker processes.

Every run is an independent SUMO simulation in its own process (libsumo allows one per
process, ../shared/notes/sumo-rail.md); ``concurrent.futures`` spreads them over
``jobs`` processes.  The capacity package itself never imports libsumo: the worker
imports ``traci_control.simulation`` when it starts.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from capacity.analytic import appendix_c_tph
from capacity.headway import HeadwaySearch, Probe, judge
from capacity.ieee1698 import sbd_distance_m
from capacity.records import RunRecords
from capacity.runspec import (
    MOVING_BLOCK_KINDS,
    RunSpec,
    SchemePlan,
    adhesion_setup,
    run_spec,
    sbd_of,
    scheme_plan,
    stock_of,
)
from capacity.study import Study

Progress = Callable[[str], None]


@dataclass(slots=True)
class SafetyTally:
    """Safety measured over every run of a scheme (capacity.records.Approach)."""

    approaches: int = 0
    overruns: int = 0
    min_margin_m: float = math.inf
    adhesion_limited_steps: int = 0

    def add(self, records: RunRecords) -> None:
        self.approaches += len(records.approaches)
        self.overruns += records.overruns
        self.min_margin_m = min(self.min_margin_m, records.min_margin_m)
        self.adhesion_limited_steps += records.adhesion_limited_steps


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

    @property
    def tph(self) -> float:
        return 3600.0 / self.min_headway_s


def _simulate(spec: RunSpec) -> RunRecords:
    from traci_control.simulation import run  # the worker imports libsumo, not the parent

    return run(spec)


def analytic_tph(study: Study, plan: SchemePlan) -> float:
    """Appendix C, TPH = 3600 v / (L_train + D_b), at the MAS (001_0580496f3dee73eb.txt).

    D_b is the separation the scheme needs at line speed on plain track: the worst-case SBD
    (plus margin) for moving block; for fixed block one block plus the service braking
    distance (the follower must see the block ahead clear when it would start to brake).
    """
    mas_mps = study.network.mas_mps
    stock = stock_of(study)
    d_b = separation_m(study, plan)
    if plan.kind in MOVING_BLOCK_KINDS:
        d_b += plan.margin_m
    else:
        d_b += mas_mps**2 / (2.0 * stock.service_decel_mps2)
    return float(appendix_c_tph(mas_mps, stock.length_m, d_b))


def separation_m(study: Study, plan: SchemePlan) -> float:
    """SBD at the MAS (moving block) or the (mean) block length (fixed block).

    The statistical and adhesion SBDs are their on-board tables' values at the MAS, the
    adhesion one for open rail (no zone) in the scheme's weather once any rain has set in.
    """
    mas_mps = study.network.mas_mps
    if plan.sbd_table is not None:
        return plan.sbd_table.distance_at_m(mas_mps)
    setup = adhesion_setup(study.adhesion, plan)
    if plan.adhesion_tables is not None and setup is not None:
        mu = setup.field.mu_at(-math.inf, math.inf)
        return plan.adhesion_tables.for_mu(mu).distance_at_m(mas_mps)
    if plan.kind == "moving-block-worst-case":
        return float(sbd_distance_m(mas_mps, sbd_of(study)))
    return plan.block_length_m or _mean_block_m(plan)


def _mean_block_m(plan: SchemePlan) -> float:
    positions = plan.signal_positions_m or (0.0, 1.0)
    return (positions[-1] - positions[0]) / max(len(positions) - 1, 1)


def plans_of(study: Study) -> list[SchemePlan]:
    sbd = sbd_of(study)
    mas, dt, stock = study.network.mas_mps, study.simulation.step_length_s, stock_of(study)
    return [scheme_plan(s, sbd, mas, dt, stock) for s in study.schemes]


def run_study(study: Study, runs_dir: Path, progress: Progress = print) -> list[SchemeResult]:
    """All runs of the study; per-run CSVs go under ``runs_dir``."""
    plans = plans_of(study)
    jobs = study.simulation.jobs or os.cpu_count() or 1
    context = multiprocessing.get_context("spawn")
    safety = {p.label: SafetyTally() for p in plans}
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        unimpeded = _unimpeded(study, plans, pool, runs_dir, safety)
        searches = _search(study, plans, unimpeded, pool, runs_dir, progress, safety)
    return [_result(study, p, unimpeded[p.label], searches[p.label], safety[p.label])
            for p in plans]


def _unimpeded(study: Study, plans: list[SchemePlan], pool: ProcessPoolExecutor,
               runs_dir: Path, safety: dict[str, SafetyTally]) -> dict[str, dict[str, float]]:
    """Run time of a lone train per direction under each scheme."""
    headway_s = study.sweep.coarse_headways_s[-1]
    futures = {p.label: pool.submit(_simulate, run_spec(study, p, headway_s, n_trains=1))
               for p in plans}
    result = {}
    for label, future in futures.items():
        records = future.result()
        safety[label].add(records)
        records.write_csv(runs_dir / label / "unimpeded")
        frame = records.run_time_frame()
        result[label] = dict(zip(frame["direction"], frame["run_time_s"], strict=True))
    return result


def _search(study: Study, plans: list[SchemePlan], unimpeded: dict[str, dict[str, float]],
            pool: ProcessPoolExecutor, runs_dir: Path, progress: Progress,
            safety: dict[str, SafetyTally]) -> dict[str, HeadwaySearch]:
    sweep = study.sweep
    searches = {p.label: HeadwaySearch(sweep.coarse_headways_s, sweep.resolution_s)
                for p in plans}
    by_label = {p.label: p for p in plans}
    running: dict[Future[RunRecords], tuple[str, float]] = {}
    while True:
        for label, search in searches.items():
            busy = {h for lab, h in running.values() if lab == label}
            for h in search.pending():
                if h not in busy:
                    spec = run_spec(study, by_label[label], h)
                    running[pool.submit(_simulate, spec)] = (label, h)
        if not running:
            return searches
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            label, h = running.pop(future)
            records = future.result()
            safety[label].add(records)
            records.write_csv(runs_dir / label / f"headway-{h:g}s")
            probe = judge(h, records.run_time_frame(), unimpeded[label], sweep.tolerance)
            searches[label].record(probe)
            verdict = "ok" if probe.passed else "late"
            progress(f"  {label:<28} headway {h:7.1f} s  worst delay {probe.max_excess:6.1%}"
                     f"  {verdict}")


def _result(study: Study, plan: SchemePlan, unimpeded_s: dict[str, float],
            search: HeadwaySearch, safety: SafetyTally) -> SchemeResult:
    probes = tuple(sorted(search.probes.values(), key=lambda p: p.headway_s))
    return SchemeResult(plan, separation_m(study, plan), unimpeded_s, probes, search.min_headway_s,
                        search.status, analytic_tph(study, plan), safety)

