"""What a run's trains carry on board, built from its RunSpec: each type's on-board model,
the adhesion loop, ETCS units or the PTC freight loop, joined into the run's supervision
(traci_control.supervision), and the interlocking's reach per type
(traci_control.route_authority)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np

from capacity.braking.onboard import AuthorityModel, SbdSupervisionModel, ServiceBrakingModel
from capacity.braking.reach import ReachTable
from capacity.model.schemes import Separation
from capacity.model.track import TrackDatabase
from capacity.model.track_graph import TrackGraph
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

#: An ETCS or PTC train's reach, as a multiple of its service braking reach (its own
#: supervision brakes earlier: reaction, build-up, guaranteed rates).
FOREIGN_REACH_SCALE: Final = 2.0
_FOREIGN: Final = (Separation.ETCS, Separation.PTC)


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
    on-board model needs (ETCS and PTC trains, whose supervision is not an AuthorityModel:
    ``FOREIGN_REACH_SCALE`` times their service braking reach)."""
    top_mps = spec.mas_mps * MAX_SPEED_FACTOR
    scale = FOREIGN_REACH_SCALE if spec.scheme.kind.separation in _FOREIGN else 1.0
    reaches = [ReachTable.of(a, top_mps, scale) for a in make_authorities(spec)]
    return RouteAuthority.of(graph, tracks, reaches, [s.max_accel_mps2 for s in spec.mix],
                             top_mps, spec.step_length_s)
