"""What a run's trains carry on board, built from its RunSpec: each type's on-board model,
the adhesion loop, ETCS units or the PTC freight loop, joined into the run's supervision
(traci_control.supervision), and the interlocking's reach per type
(traci_control.route_authority)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from capacity.model.track import TrackDatabase
from capacity.model.track_graph import TrackGraph
from capacity.run.onboard_models import make_authorities, reach_tables
from capacity.run.spec import MAX_SPEED_FACTOR, RunSpec
from traci_control import sumo_api
from traci_control.adhesion_loop import AdhesionLoop
from traci_control.etcs_supervisor import EtcsSupervisor
from traci_control.freight import FreightLoop
from traci_control.interlocking import Release
from traci_control.port import TrainPort
from traci_control.route_authority import RouteAuthority
from traci_control.supervision import (
    AdhesionSupervision,
    EtcsSupervision,
    FreightSupervision,
    ModelSupervision,
    Supervision,
)


@dataclass(frozen=True, slots=True)
class OnboardSystems:
    """The run's supervision and the systems behind it (their counters go in the records)."""

    supervision: Supervision
    adhesion: AdhesionLoop | None = None
    etcs: EtcsSupervisor | None = None
    freight: FreightLoop | None = None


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
        base = AdhesionSupervision.of(adhesion, spec.scheme.type_adhesion_tables(len(spec.mix)),
                                      models, spec.step_length_s)
    etcs = EtcsSupervisor.of(tracks, spec.mix, spec.step_length_s)
    if etcs is None:
        return OnboardSystems(base, adhesion)
    if spec.record_trajectories:
        etcs.rows = []
    return OnboardSystems(EtcsSupervision(etcs, base), adhesion, etcs)


def route_authority(spec: RunSpec, tracks: Mapping[str, TrackDatabase], graph: TrackGraph,
                    terminal_routes: frozenset[str] = frozenset()) -> RouteAuthority | None:
    """The run's interlocking, each train type holding its track as far ahead as its own
    on-board system needs (docs/models/interlocking.md, "How far ahead"), with the scheme's
    route setting time and release (fixed block)."""
    top_mps = spec.mas_mps * MAX_SPEED_FACTOR
    plan = spec.scheme
    return RouteAuthority.of(graph, tracks, reach_tables(spec, top_mps),
                             [s.max_accel_mps2 for s in spec.mix],
                             _highest_speed_mps(spec, tracks, top_mps), spec.step_length_s,
                             plan.kind.moving_block, plan.route_setting_s, Release(plan.release),
                             terminal_routes)


def _highest_speed_mps(spec: RunSpec, tracks: Mapping[str, TrackDatabase], top_mps: float
                       ) -> float:
    """The highest speed a train's supervision lets it reach: the line's top speed plus the
    speed tolerance (the controller's check: a violation above it), or ``top_mps`` (the vType's)
    for PTC freight, whose engineer's own speed is checked by PTC's overspeed rule alone."""
    if spec.ptc is not None:
        return top_mps
    line_mps = max(max(t.speed_limits_mps) for t in tracks.values())
    return min(top_mps, line_mps + spec.speed_tolerance_mps)
