"""What a run's trains carry on board, built from its RunSpec: each type's on-board model,
the adhesion loop, ETCS units or the PTC freight loop, joined into the run's supervision
(traci_control.supervision), and the interlocking's reach per type
(traci_control.route_authority)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import Final

import numpy as np

from capacity.braking.onboard import AuthorityModel, SbdSupervisionModel, ServiceBrakingModel
from capacity.braking.reach import ReachTable
from capacity.model.schemes import Separation
from capacity.model.stock import RollingStock
from capacity.model.track import TrackDatabase
from capacity.model.track_graph import TrackGraph
from capacity.ptc.driving import penalty_separation_m
from capacity.run.spec import MAX_SPEED_FACTOR, RunSpec
from traci_control import sumo_api
from traci_control.adhesion_loop import AdhesionLoop
from traci_control.etcs_supervisor import EtcsSupervisor
from traci_control.freight import FreightLoop
from traci_control.port import TrainPort
from traci_control.route_authority import RouteAuthority
from traci_control.supervision import (
    AdhesionSupervision,
    EtcsSupervision,
    FreightSupervision,
    ModelSupervision,
    Supervision,
)

#: An ETCS train's reach, as a multiple of its service braking reach (its own supervision
#: brakes earlier: reaction, build-up, guaranteed rates).
ETCS_REACH_SCALE: Final = 2.0
#: A PTC freight train's reach, as a multiple of its penalty stop + target offset on level
#: track (grades up to 1 % lengthen it), plus the engineer's warning time of travel.
PTC_REACH_SCALE: Final = 1.5
PTC_REACH_POINTS: Final = 12


@dataclass(frozen=True, slots=True)
class OnboardSystems:
    """The run's supervision and the systems behind it (their counters go in the records)."""

    supervision: Supervision
    adhesion: AdhesionLoop | None = None
    etcs: EtcsSupervisor | None = None
    freight: FreightLoop | None = None


def make_authority(spec: RunSpec) -> AuthorityModel:
    """The on-board model of the study's train (the first of ``make_authorities``)."""
    return make_authorities(spec)[0]


def make_authorities(spec: RunSpec) -> list[AuthorityModel]:
    """Each train type's on-board model; the adhesion scheme's lowest-adhesion table stands in
    until it looks up the adhesion ahead."""
    plan, dt = spec.scheme, spec.step_length_s
    if plan.sbd_table is not None:
        return [SbdSupervisionModel(plan.sbd_table, dt)] * len(spec.mix)
    if plan.adhesion_tables is not None:
        return [SbdSupervisionModel(plan.adhesion_tables.tables[0], dt)] * len(spec.mix)
    if plan.kind.separation is Separation.WORST_CASE_SBD:
        top_mps = spec.mas_mps * MAX_SPEED_FACTOR
        return [SbdSupervisionModel.from_parameters(p, top_mps, dt) for p in spec.mix_sbds]
    return [ServiceBrakingModel(s.service_decel_mps2, dt) for s in spec.mix]


def onboard_systems(spec: RunSpec, tracks: Mapping[str, TrackDatabase],
                    port: TrainPort = sumo_api) -> OnboardSystems:
    """The run's on-board systems; one seeded generator per system (the run's seed)."""
    models = ModelSupervision(make_authorities(spec),
                              tuple(s.emergency_decel_mps2 for s in spec.mix))
    if spec.ptc is not None:
        freight = FreightLoop(tracks, spec.mix, spec.ptc, np.random.default_rng(spec.seed),
                              spec.step_length_s)
        return OnboardSystems(FreightSupervision(freight), freight=freight)
    adhesion = None
    base: ModelSupervision | AdhesionSupervision = models
    if spec.adhesion is not None:
        adhesion = AdhesionLoop(spec.adhesion, tracks, spec.stock.emergency_decel_mps2,
                                spec.scheme.map_rules, np.random.default_rng(spec.seed), port)
        base = AdhesionSupervision.of(adhesion, spec.scheme.adhesion_tables, models,
                                      spec.step_length_s)
    etcs = EtcsSupervisor.of(tracks, spec.mix, spec.step_length_s)
    if etcs is None:
        return OnboardSystems(base, adhesion)
    if spec.record_trajectories:
        etcs.rows = []
    return OnboardSystems(EtcsSupervision(etcs, base), adhesion, etcs)


def route_authority(spec: RunSpec, tracks: Mapping[str, TrackDatabase], graph: TrackGraph
                    ) -> RouteAuthority | None:
    """The run's interlocking, each train type holding its track as far ahead as its own
    on-board system needs (docs/models/interlocking.md, "How far ahead")."""
    top_mps = spec.mas_mps * MAX_SPEED_FACTOR
    return RouteAuthority.of(graph, tracks, _reaches(spec, top_mps),
                             [s.max_accel_mps2 for s in spec.mix], top_mps, spec.step_length_s,
                             spec.scheme.kind.moving_block)


def _reaches(spec: RunSpec, top_mps: float) -> list[ReachTable]:
    """Each type's reach: its on-board model's; an ETCS train ``ETCS_REACH_SCALE`` times its
    service curve's; a PTC freight train from its penalty stop (``PTC_REACH_SCALE``)."""
    if (ptc := spec.ptc) is not None:
        return [ReachTable.of_distances(partial(_ptc_reach_m, stock, ptc.rules.warning_s),
                                        top_mps, PTC_REACH_POINTS) for stock in spec.mix]
    scale = ETCS_REACH_SCALE if spec.scheme.kind.separation is Separation.ETCS else 1.0
    return [ReachTable.of(a, top_mps, scale) for a in make_authorities(spec)]


def _ptc_reach_m(stock: RollingStock, warning_s: float, speed_mps: float) -> float:
    return PTC_REACH_SCALE * penalty_separation_m(stock, speed_mps) + speed_mps * warning_s
