"""Each train type's on-board model and its reach, from a RunSpec (pure: no SUMO).

The on-board model turns the distance to a limit into a permitted speed
(capacity.braking.onboard); its reach is how far ahead the interlocking holds the train's
track (capacity.braking.reach, docs/models/interlocking.md, "How far ahead").  The controller's
on-board systems (traci_control.onboard_systems) run these models; the study checks use their
reach (a terminal's overrun, capacity.apps.study_run).
"""

from __future__ import annotations

from functools import partial
from typing import Final

from capacity.braking.onboard import AuthorityModel, SbdSupervisionModel, ServiceBrakingModel
from capacity.braking.reach import ReachTable, model_reach_m
from capacity.model.schemes import Separation
from capacity.model.stock import RollingStock
from capacity.ptc.driving import penalty_separation_m
from capacity.run.spec import MAX_SPEED_FACTOR, RunSpec

#: An ETCS train's reach, as a multiple of its service braking reach (its own supervision
#: brakes earlier: reaction, build-up, guaranteed rates).
ETCS_REACH_SCALE: Final = 2.0
#: A PTC freight train's reach, as a multiple of its penalty stop + target offset on level
#: track (grades up to 1 % lengthen it), plus the engineer's warning time of travel.
PTC_REACH_SCALE: Final = 1.5
PTC_REACH_POINTS: Final = 12


def make_authority(spec: RunSpec) -> AuthorityModel:
    """The on-board model of the study's train (the first of ``make_authorities``)."""
    return make_authorities(spec)[0]


def make_authorities(spec: RunSpec) -> list[AuthorityModel]:
    """Each train type's on-board model; the adhesion scheme's lowest-adhesion table stands in
    until it looks up the adhesion ahead (each type's own statistical or adhesion tables,
    capacity.run.statistical_plans)."""
    plan, dt, n = spec.scheme, spec.step_length_s, len(spec.mix)
    if plan.sbd_table is not None:
        return [SbdSupervisionModel(t, dt) for t in plan.type_sbd_tables(n)]
    if plan.adhesion_tables is not None:
        return [SbdSupervisionModel(t.tables[0], dt) for t in plan.type_adhesion_tables(n)]
    if plan.kind.separation is Separation.WORST_CASE_SBD:
        top_mps = spec.mas_mps * MAX_SPEED_FACTOR
        return [SbdSupervisionModel.from_parameters(p, top_mps, dt) for p in spec.mix_sbds]
    return [ServiceBrakingModel(s.service_decel_mps2, dt) for s in spec.mix]


def reach_tables(spec: RunSpec, top_mps: float | None = None) -> list[ReachTable]:
    """Each type's reach: its on-board model's; an ETCS train ``ETCS_REACH_SCALE`` times its
    service curve's; a PTC freight train from its penalty stop (``PTC_REACH_SCALE``); up to
    ``top_mps`` (None: the run's top speed, its MAS times MAX_SPEED_FACTOR)."""
    if top_mps is None:
        top_mps = spec.mas_mps * MAX_SPEED_FACTOR
    if (ptc := spec.ptc) is not None:
        return [ReachTable.of_distances(partial(_ptc_reach_m, stock, ptc.rules.warning_s),
                                        top_mps, PTC_REACH_POINTS) for stock in spec.mix]
    scale = ETCS_REACH_SCALE if spec.scheme.kind.separation is Separation.ETCS else 1.0
    return [ReachTable.of(a, top_mps, scale) for a in make_authorities(spec)]


def _ptc_reach_m(stock: RollingStock, warning_s: float, speed_mps: float) -> float:
    return PTC_REACH_SCALE * penalty_separation_m(stock, speed_mps) + speed_mps * warning_s


def creep_reach_m(spec: RunSpec, creep_mps: float) -> float:
    """The longest of the types' reaches at ``creep_mps``: how far from its MA a train must
    stop for its on-board system still to let it creep on (a terminal's stopping point)."""
    if (ptc := spec.ptc) is not None:
        return max(_ptc_reach_m(s, ptc.rules.warning_s, creep_mps) for s in spec.mix)
    scale = ETCS_REACH_SCALE if spec.scheme.kind.separation is Separation.ETCS else 1.0
    return max(scale * model_reach_m(a, creep_mps) for a in make_authorities(spec))
