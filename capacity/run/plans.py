"""A study resolved into independent simulation runs: schemes into plans, points into RunSpecs.

Default fixed-block length: the worst-case IEEE 1698 SBD at the MAS (Thurston 2012 §3.2, eq 6:
3530 ft at 50 mph) divided over the blocks an aspect sequence warns across: one block for 2 and
3 aspects, two blocks for 4 aspects (length SBD / max(N - 2, 1)).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Final

from capacity.adhesion.estimator import AdhesionEstimator
from capacity.adhesion.field import AdhesionField, AdhesionZone, ContaminantSensor
from capacity.braking.ieee1698 import Ieee1698Parameters, sbd_distance_m
from capacity.core.units import m_to_ft
from capacity.model.schemes import SchemeKind, Separation
from capacity.model.stock import RollingStock
from capacity.model.track_graph import routes_share_track
from capacity.ptc.driving import PtcSetup
from capacity.ptc.engineer import EngineerRules
from capacity.ptc.perturbation import Spreads
from capacity.run.spec import (
    MAX_SPEED_FACTOR,
    AdhesionSetup,
    RunSpec,
    SchemePlan,
    StopTime,
    Timetable,
    TrainSchedule,
    built_network,
)
from capacity.run.statistical_plans import (
    SbdTrain,
    SbdTrains,
    nominal_braking_warning,
    statistical_plan,
    statistical_warnings,
)
from capacity.study.adhesion import AdhesionConfig
from capacity.study.ptc import PtcConfig
from capacity.study.sbd_sources import TrainSbd, train_sbd
from capacity.study.schema import Study
from capacity.study.schemes import (
    AnySchemeConfig,
    FixedBlockConfig,
    MovingBlockAdhesionConfig,
    MovingBlockConfig,
    MovingBlockEtcsConfig,
    MovingBlockPtcConfig,
    MovingBlockStatisticalConfig,
    scheme_label,
)
from capacity.study.stock import stock_from_config
from networks.branch_rules import branch_of
from networks.build import BuiltNetwork, build_network, default_corridor
from networks.lrt import CorridorSpec
from networks.track_graph import track_graph
from networks.user import UserLine, load_user_line, user_network

#: The estimator's prior coefficients (dry, water, grease): conservative for the contaminant
#: channels, so that rail a train has never observed wet counts as poor, not as dry.
ESTIMATOR_PRIOR: Final = (0.15, 0.04, 0.03)


def _has_types(study: Study) -> bool:
    return bool(study.timetable.mix or study.timetable.departures)


def user_line_of(study: Study) -> UserLine | None:
    """The study's user network (ValueError naming the line.toml key), or None."""
    if study.network.folder is None:
        return None
    return load_user_line(Path(study.network.folder))


def line_notes(study: Study) -> tuple[str, ...]:
    """What deriving the user line's directions from its ptLines left out or guessed
    (networks.ptline_lines), for the console and the report; none for a generated line."""
    line = user_line_of(study)
    return () if line is None else line.notes


def network_for(study: Study, plan: SchemePlan) -> BuiltNetwork:
    """The network a scheme of the study runs on (a user line's files are checked)."""
    line = user_line_of(study)
    if line is not None:
        return user_network(line)
    return build_network(corridor_for(study, plan))


def corridor_of(study: Study) -> CorridorSpec:
    """The generated line of the study's [network] (ValueError for an impossible layout)."""
    n = study.network
    positions = n.station_positions_m
    return dataclasses.replace(
        default_corridor(),
        n_stations=len(positions) if positions else n.n_stations,
        station_spacing_m=n.station_spacing_m,
        line_length_m=positions[-1] if positions else n.station_spacing_m * (n.n_stations - 1),
        mas_mps=n.mas_mps,
        entry_track_m=n.entry_track_m,
        exit_track_m=n.exit_track_m,
        platform_length_m=n.platform_length_m,
        speed_limits=n.speed_limits,
        gradients=n.gradients,
        curves=n.curves,
        station_positions_m=positions,
        station_dwell_s=n.station_dwell_s,
        single_track_m=n.single_track_m,
        terminal=n.terminal,
        buffer_overrun_m=n.buffer_overrun_m,
        branch=branch_of(n.branch_junction_m, n.branch_station_positions_m, n.branch_junction),
    )


def corridor_for(study: Study, scheme: SchemePlan) -> CorridorSpec:
    """The line a scheme runs on: fixed block adds its signals to the SUMO network (a user
    network keeps its own rail signals)."""
    corridor = corridor_of(study)
    if scheme.kind.moving_block or study.network.folder is not None:
        return corridor
    return dataclasses.replace(
        corridor, block_length_m=scheme.block_length_m, signal_offsets_m=scheme.signal_positions_m
    )


def stock_of(study: Study) -> RollingStock:
    return stock_from_config(study.rolling_stock)


def sbd_of(study: Study) -> Ieee1698Parameters:
    """The study train's worst-case SBD parameters (capacity.study.sbd_sources): from the
    train, with the study's and the train's own overrides."""
    return sbd_sources_of(study).parameters


def sbd_warnings(study: Study) -> list[str]:
    """What ``validate`` and ``run`` warn of in the trains' SBDs: parameters borrowed from
    the LRV (another train's safety case), a nominal emergency rate taken as the guaranteed
    one, and (a generated line) an SBD at the MAS longer than the station spacing; the
    statistical and adhesion SBDs' in capacity.run.statistical_plans."""
    worst = _worst_case_warnings(study) if _uses_ieee_sbd(study) else []
    return list(dict.fromkeys(worst + statistical_warnings(study)))


def _worst_case_warnings(study: Study) -> list[str]:
    warnings, trains = [], {t.train: t for t in study.train_sbds()}
    for t in trains.values():
        if t.borrowed:
            warnings.append(f"train {t.train!r}: its worst-case SBD takes {', '.join(t.borrowed)} "
                            "from the LRV of Thurston 2012 §3.2, another train's values; give "
                            "its own in [sbd] or the train's sbd")
        if t.nominal_braking:
            warnings.append(nominal_braking_warning(t.train, t.parameters.brake_rate_mps2))
    if study.network.folder is None:
        spacing_m = study.network.station_spacing_m
        for t in trains.values():
            sbd_m = float(sbd_distance_m(study.network.mas_mps, t.parameters))
            if sbd_m > spacing_m:
                warnings.append(f"train {t.train!r}: its worst-case SBD at the MAS ({sbd_m:.0f} m) "
                                f"is longer than the station spacing ({spacing_m:.0f} m)")
    return warnings


def _uses_ieee_sbd(study: Study) -> bool:
    """Whether a scheme runs on the IEEE 1698 SBD: moving-block-worst-case's supervision, or
    fixed blocks on a generated line whose length follows from the SBD (the statistical and
    adhesion schemes' SBDs are their sbd_config's made the train's, ETCS and PTC have their
    own curves)."""
    return any(isinstance(s, MovingBlockConfig) or (
        isinstance(s, FixedBlockConfig) and study.network.folder is None
        and s.block_length_m is None and s.signal_positions_m is None)
        for s in study.schemes)


def sbd_sources_of(study: Study) -> TrainSbd:
    """The study train's SBD parameters with their sources."""
    stock = study.rolling_stock
    return train_sbd(stock_of(study), study.sbd.overrides(),
                     stock.sbd.overrides() if stock.sbd else None, stock.name)


def scheme_plan(
    config: AnySchemeConfig, sbd: Ieee1698Parameters, mas_mps: float, step_length_s: float = 1.0,
    stock: RollingStock | None = None, trains: SbdTrains | None = None,
) -> SchemePlan:
    """Resolve a scheme's configuration; the moving-block SBD tables are computed here, for
    each of ``trains`` (capacity.run.statistical_plans.sbd_trains; None: ``stock`` alone, as
    the library has it)."""
    label = scheme_label(config)
    if isinstance(config, MovingBlockConfig | MovingBlockPtcConfig | MovingBlockEtcsConfig):
        return SchemePlan(SchemeKind(config.type), label, margin_m=config.margin_m)
    if isinstance(config, MovingBlockStatisticalConfig | MovingBlockAdhesionConfig):
        if trains is None:
            if stock is None:
                raise ValueError(f"{label}: a statistical SBD needs the train it is made for")
            trains = SbdTrains(SbdTrain.of_stock(stock))
        return statistical_plan(config, trains, mas_mps * MAX_SPEED_FACTOR, step_length_s)
    block_m = config.block_length_m
    if block_m is None and config.signal_positions_m is None:
        block_m = float(sbd_distance_m(mas_mps, sbd)) / max(config.aspects - 2, 1)
    return SchemePlan(
        SchemeKind(config.type),
        label,
        aspects=config.aspects,
        block_length_m=block_m,
        signal_positions_m=config.signal_positions_m,
        overlap_m=config.overlap_m,
        route_setting_s=config.route_setting_s,
        release=config.release,
    )


def open_rail_mu(study: Study, plan: SchemePlan) -> float:
    """True adhesion of rail without films in the plan's weather once any rain has set in."""
    setup = adhesion_setup(study.adhesion, plan)
    field = setup.field if setup is not None else AdhesionField()
    return field.mu_at(-math.inf, math.inf)


def adhesion_setup(config: AdhesionConfig | None, plan: SchemePlan) -> AdhesionSetup | None:
    """The run's adhesion world: the study's [adhesion], the plan's rain; None if neither."""
    if config is None and plan.kind.separation is not Separation.ADHESION_SBD:
        return None
    c = config or AdhesionConfig()
    rain_s = c.rain_start_s if plan.rain_start_s is None else plan.rain_start_s
    zones = tuple(AdhesionZone(z.start_m, z.end_m, z.kind, z.level) for z in c.zones)
    field = AdhesionField(zones, rain_s, c.rain_ramp_s, c.rain_level, c.mu_dry, c.mu_water,
                          c.mu_grease)
    return AdhesionSetup(
        field,
        ContaminantSensor(c.sensor_noise_sd, c.quantisation_bits),
        AdhesionEstimator(c.forgetting_factor, initial_coefficients=ESTIMATOR_PRIOR),
        c.observation_noise_sd,
        c.observe_accel_mps2,
    )


def ptc_setup(config: PtcConfig | None) -> PtcSetup | None:
    """The run's PTC freight operation from the study's [ptc] (None without one)."""
    if config is None:
        return None
    rules = EngineerRules(warning_s=config.warning_s, release_s=config.release_s,
                          release_min_ft=m_to_ft(config.release_min_m),
                          service_reduction_psi=config.service_reduction_psi)
    return PtcSetup(rules, Spreads(**config.spreads.model_dump()), config.reaction_median_s,
                    config.reaction_log_sd, config.far_cycle_s)


def timetable_of(study: Study, headway_s: float | None = None) -> Timetable:
    t = study.timetable
    return Timetable(
        headway_s=t.headway_s if headway_s is None else headway_s,
        trains_per_direction=t.trains_per_direction,
        dwell_s=t.dwell_s,
        directions=t.directions,
        stop_at_stations=t.stop_at_stations,
        departures=_departures(study),
        phases=tuple((d, t.phases[d]) for d in t.directions if d in t.phases),
        layover_s=t.layover_s,
        priorities=tuple((d, t.priorities[d]) for d in t.directions if d in t.priorities),
        schedules=_schedules(study),
    )


def _departures(study: Study) -> tuple[tuple[float, str, int], ...]:
    names = list(dict.fromkeys(d.train for d in study.timetable.departures))
    return tuple((d.time_s, d.direction, names.index(d.train))
                 for d in study.timetable.departures)


def _schedules(study: Study) -> tuple[TrainSchedule, ...]:
    """The given trains' names and stop schedules (none while no train has either: the run
    keys of the timetables without them stay what they were)."""
    given = study.timetable.departures
    if not any(d.name or d.stops for d in given):
        return ()
    return tuple(TrainSchedule(d.name or "", tuple(StopTime(s.stop, s.dwell_s, s.until_s)
                                                   for s in d.stops)) for d in given)


def lone_run_groups(study: Study, scheme: SchemePlan) -> list[tuple[str, ...] | None]:
    """The directions a scheme's unimpeded runs run together (None: all at once): where
    they share track, one at a time; the directions of trains turning back at a terminal
    come with the direction they turn back from."""
    directions = study.timetable.directions
    if len(directions) == 1 or not directions_share_track(study, scheme):
        return [None]
    turned = built_network(run_spec(study, scheme, study.timetable.headway_s, 1)).turned_back
    return [(d,) for d in directions if d not in turned]


def directions_share_track(study: Study, scheme: SchemePlan) -> bool:
    """Whether trains of different directions run over the same physical track (single
    track, a shared platform): their lone runs then run one direction at a time."""
    spec = run_spec(study, scheme, study.timetable.headway_s, 1)
    net = built_network(spec)
    graph = track_graph(net.net_file, net.additional_file)
    return routes_share_track(graph, [net.routes[d] for d in spec.timetable.directions])


def run_spec(
    study: Study,
    scheme: SchemePlan,
    headway_s: float,
    n_trains: int | None = None,
    offset_s: float = 0.0,
) -> RunSpec:
    """One run of ``scheme`` at ``headway_s``, the directions after the first shifted by
    ``offset_s`` (the scan search); ``n_trains=1`` gives the unimpeded run."""
    timetable = dataclasses.replace(timetable_of(study, headway_s), offset_s=offset_s)
    if n_trains is not None:  # a lone train: the generated timetable, not the given one
        timetable = dataclasses.replace(timetable, trains_per_direction=n_trains, departures=(),
                                        schedules=())
    # the offset is named only when there is one: the runs without keep their keys
    offset = f", offset {offset_s:g} s" if offset_s else ""
    run_id = (
        f"{scheme.label} at headway {headway_s:g} s{offset} "
        f"({timetable.trains_per_direction} trains per direction)"
    )
    sim = study.simulation
    return RunSpec(
        run_id=run_id,
        corridor=corridor_for(study, scheme),
        stock=stock_of(study),
        sbd=sbd_of(study),
        scheme=scheme,
        timetable=timetable,
        step_length_s=sim.step_length_s,
        seed=sim.seed,
        speed_tolerance_mps=sim.speed_tolerance_mps,
        adhesion=adhesion_setup(study.adhesion, scheme),
        user_line=user_line_of(study),
        train_types=study.train_types() if _has_types(study) else (),
        train_sbds=tuple(t.parameters for t in study.train_sbds()) if _has_types(study)
        else (),
        ptc=ptc_setup(study.ptc),
    )
