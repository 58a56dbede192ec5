"""A study resolved into independent simulation runs (pure data, picklable).

``SchemePlan`` fixes everything a signalling scheme needs before any run starts, so the
summary can state the block length or SBD it used.  Default fixed-block length: the
worst-case IEEE 1698 SBD at the MAS (001_0580496f3dee73eb.txt §3.2, eq 6: 3530 ft at
50 mph) divided over the blocks an aspect sequence warns across: one block for 2 and 3
aspects, two blocks for 4 aspects (length SBD / max(N - 2, 1)).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from capacity.ieee1698 import Ieee1698Parameters, sbd_distance_m
from capacity.stock import BUILT_IN_STOCK, RollingStock
from capacity.study import FixedBlockConfig, MovingBlockConfig, Study, scheme_label
from networks.build import default_corridor
from networks.lrt import CorridorSpec


@dataclass(frozen=True, slots=True)
class SchemePlan:
    kind: str  # "fixed-block" | "moving-block-worst-case"
    label: str
    aspects: int = 3
    block_length_m: float | None = None
    signal_positions_m: tuple[float, ...] | None = None
    margin_m: float = 0.0


@dataclass(frozen=True, slots=True)
class Timetable:
    headway_s: float
    trains_per_direction: int
    dwell_s: float
    directions: tuple[str, ...]
    stop_at_stations: bool


@dataclass(frozen=True, slots=True)
class RunSpec:
    run_id: str
    corridor: CorridorSpec
    stock: RollingStock
    sbd: Ieee1698Parameters
    scheme: SchemePlan
    timetable: Timetable
    step_length_s: float
    seed: int
    speed_tolerance_mps: float = 0.05


def corridor_of(study: Study) -> CorridorSpec:
    n = study.network
    return dataclasses.replace(
        default_corridor(),
        n_stations=n.n_stations,
        station_spacing_m=n.station_spacing_m,
        line_length_m=n.station_spacing_m * (n.n_stations - 1),
        mas_mps=n.mas_mps,
        entry_track_m=n.entry_track_m,
        exit_track_m=n.exit_track_m,
    )


def corridor_for(study: Study, scheme: SchemePlan) -> CorridorSpec:
    """The line a scheme runs on: fixed block adds its signals to the SUMO network."""
    corridor = corridor_of(study)
    if scheme.kind != "fixed-block":
        return corridor
    return dataclasses.replace(
        corridor, block_length_m=scheme.block_length_m, signal_offsets_m=scheme.signal_positions_m
    )


def stock_of(study: Study) -> RollingStock:
    s = study.rolling_stock
    return BUILT_IN_STOCK[s.name](length_m=s.length_m, service_decel_mps2=s.service_decel_mps2)


def sbd_of(study: Study) -> Ieee1698Parameters:
    return Ieee1698Parameters(**study.sbd.overrides())


def scheme_plan(
    config: FixedBlockConfig | MovingBlockConfig, sbd: Ieee1698Parameters, mas_mps: float
) -> SchemePlan:
    label = scheme_label(config)
    if isinstance(config, MovingBlockConfig):
        return SchemePlan(config.type, label, margin_m=config.margin_m)
    block_m = config.block_length_m
    if block_m is None and config.signal_positions_m is None:
        block_m = float(sbd_distance_m(mas_mps, sbd)) / max(config.aspects - 2, 1)
    return SchemePlan(
        config.type,
        label,
        aspects=config.aspects,
        block_length_m=block_m,
        signal_positions_m=config.signal_positions_m,
    )


def timetable_of(study: Study, headway_s: float | None = None) -> Timetable:
    t = study.timetable
    return Timetable(
        headway_s=t.headway_s if headway_s is None else headway_s,
        trains_per_direction=t.trains_per_direction,
        dwell_s=t.dwell_s,
        directions=t.directions,
        stop_at_stations=t.stop_at_stations,
    )


def run_spec(
    study: Study,
    scheme: SchemePlan,
    headway_s: float,
    n_trains: int | None = None,
) -> RunSpec:
    """One run of ``scheme`` at ``headway_s``; ``n_trains=1`` gives the unimpeded run."""
    timetable = timetable_of(study, headway_s)
    if n_trains is not None:
        timetable = dataclasses.replace(timetable, trains_per_direction=n_trains)
    run_id = (
        f"{scheme.label} at headway {headway_s:g} s "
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
    )
