"""What one simulation run needs, as pure data (picklable): the types the simulation reads.

``SchemePlan`` fixes everything a signalling scheme needs before any run starts, so the
summary can state the block length or SBD it used; capacity.run.plans resolves a study into
these.  Nothing here knows the study file: ``traci_control`` imports this module, never the
study parsing.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Final, Literal, TypeVar

from capacity.adhesion.estimator import AdhesionEstimator
from capacity.adhesion.field import AdhesionField, ContaminantSensor
from capacity.adhesion.map import MapRules
from capacity.braking.ieee1698 import Ieee1698Parameters
from capacity.braking.sbd_table import AdhesionTables, SbdTable
from capacity.core.reprs import repr_without
from capacity.model.schemes import SchemeKind
from capacity.model.stock import RollingStock
from capacity.ptc.driving import PtcSetup
from networks.build import BuiltNetwork, build_network
from networks.lrt import CorridorSpec
from networks.user import UserLine, user_network

#: A run's temporary folder (traci_control.simulation) starts with this, then its process's pid.
RUN_TMP_PREFIX: Final = "capacity-run-"


def run_tmp_prefix() -> str:
    """The prefix of this process's run folders (a stopped worker removes what is left of
    them: capacity.run.worker_guard)."""
    return f"{RUN_TMP_PREFIX}{os.getpid()}-"


#: vType maxSpeed and the top of every SBD table, as a multiple of the MAS: only the
#: controller limits the speed.
MAX_SPEED_FACTOR: Final = 1.5
_T = TypeVar("_T")


@dataclass(frozen=True, slots=True)
class SchemePlan:
    """A scheme with everything its runs need: blocks, margin, precomputed SBD tables."""

    kind: SchemeKind
    label: str
    aspects: int = 3
    block_length_m: float | None = None
    signal_positions_m: tuple[float, ...] | None = None
    margin_m: float = 0.0
    sbd_table: SbdTable | None = None  # moving-block-statistical: the study train's
    adhesion_tables: AdhesionTables | None = None  # moving-block-adhesion: the study train's
    map_rules: MapRules | None = None  # moving-block-adhesion
    rain_start_s: float | None = None  # moving-block-adhesion: overrides the study's rain
    target_probability: float | None = None
    overlap_m: float = 0.0  # fixed block: the track beyond a signal that must be free too
    route_setting_s: float = 0.0  # fixed block: how long a signal's route takes to set
    release: Literal["sectional", "route"] = "sectional"  # fixed block: the interlocking's
    # a train mix: each type's tables in the mix's order (capacity.study.statistical_sources)
    mix_sbd_tables: tuple[SbdTable, ...] = ()
    mix_adhesion_tables: tuple[AdhesionTables, ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.route_setting_s) and self.route_setting_s >= 0.0):
            raise ValueError(f"route_setting_s must be finite and >= 0, not {self.route_setting_s}")
        if self.release not in ("sectional", "route"):
            raise ValueError(f"release must be 'sectional' or 'route', not {self.release!r}")
        if self.kind.moving_block and (self.route_setting_s or self.release != "sectional"):
            raise ValueError(f"{self.label}: route_setting_s and release are for fixed block")

    def __repr__(self) -> str:
        """The dataclass repr, without ``overlap_m``, ``route_setting_s``, ``release`` and the
        mix's tables while they are at their defaults (run keys hash the repr: the plans without
        them keep theirs)."""
        defaults = {"overlap_m": 0.0, "route_setting_s": 0.0, "release": "sectional",
                    "mix_sbd_tables": (), "mix_adhesion_tables": ()}
        return repr_without(self, {k for k, v in defaults.items() if getattr(self, k) == v})

    def type_sbd_tables(self, n_types: int) -> tuple[SbdTable, ...]:
        """Each of the ``n_types`` train types' statistical table (the study train's without a
        mix); () for another scheme."""
        if self.mix_sbd_tables:
            return _of_mix(self.label, self.mix_sbd_tables, n_types)
        return () if self.sbd_table is None else (self.sbd_table,) * n_types

    def type_adhesion_tables(self, n_types: int) -> tuple[AdhesionTables, ...]:
        """Each of the ``n_types`` train types' adhesion tables, as ``type_sbd_tables``."""
        if self.mix_adhesion_tables:
            return _of_mix(self.label, self.mix_adhesion_tables, n_types)
        return () if self.adhesion_tables is None else (self.adhesion_tables,) * n_types


def _of_mix(label: str, tables: tuple[_T, ...], n_types: int) -> tuple[_T, ...]:
    if len(tables) != n_types:
        raise ValueError(f"{label}: tables for {len(tables)} train types, not {n_types}")
    return tables


@dataclass(frozen=True, slots=True)
class AdhesionSetup:
    """The ground truth a run's trains brake on, and how they sense it.

    ``field`` positions are metres from the first station along the line; each direction's
    track has the same zones at the same line positions.
    """

    field: AdhesionField
    sensor: ContaminantSensor
    estimator: AdhesionEstimator
    observation_noise_sd: float
    observe_accel_mps2: float


@dataclass(frozen=True, slots=True)
class StopTime:
    """A given train's schedule at a stop after its first (a station id of its route): its
    least dwell there (None: the line's) and when it may leave at the earliest (None: once
    its dwell is over)."""

    stop: str
    dwell_s: float | None = None
    until_s: float | None = None

    def __post_init__(self) -> None:
        for value in (self.dwell_s, self.until_s):
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{self.stop}: dwell_s and until_s must be finite and >= 0")


@dataclass(frozen=True, slots=True)
class TrainSchedule:
    """A given train's name ("": ``<direction>_<k>``) and its schedule at its later stops."""

    name: str = ""
    stops: tuple[StopTime, ...] = ()


@dataclass(frozen=True, slots=True)
class Timetable:
    """The trains of a run: every ``headway_s`` in each direction, or the given departures.

    ``offset_s`` shifts every direction after the first of ``directions``: its train k departs
    at k * headway_s + offset_s (docs/models/headway-search.md); ``phases`` shift a direction
    by a fraction of the headway more (a service pattern).  ``layover_s``: the least time a
    train stands at a terminal (networks.terminal).  They are left out of the repr while
    0 / empty / None, so the run keys (capacity.run.store.run_key hashes the repr) of the
    runs without them stay what they were before they existed.
    """

    headway_s: float
    trains_per_direction: int
    dwell_s: float
    directions: tuple[str, ...]
    stop_at_stations: bool
    # a given timetable: (departure s, direction, train type index), the headway unused
    departures: tuple[tuple[float, str, int], ...] = ()
    offset_s: float = 0.0
    # (direction, fraction of the headway) its departures are shifted by (the pattern)
    phases: tuple[tuple[str, float], ...] = ()
    # the least time a train stands at a terminal from arrival to leaving as its next service
    # (None: the network has no terminal)
    layover_s: float | None = None
    # (direction, priority): higher first where trains claim track at once (others 0)
    priorities: tuple[tuple[str, int], ...] = ()
    # the given trains' names and schedules, one per departure (or none)
    schedules: tuple[TrainSchedule, ...] = ()

    def __post_init__(self) -> None:
        if not self.offset_s >= 0.0:  # also refuses NaN
            raise ValueError(f"offset_s must be >= 0, not {self.offset_s}")
        if self.schedules and len(self.schedules) != len(self.departures):
            raise ValueError("schedules: one per departure, or none")

    def given_ids(self) -> tuple[str, ...]:
        """The vehicle id of each given departure, in the order of ``departures``: its
        schedule's name, else ``<direction>_<k>`` numbering each direction's trains in
        timetable order."""
        ids = [""] * len(self.departures)
        count: dict[str, int] = {}
        for i in sorted(range(len(self.departures)), key=lambda i: self.departures[i]):
            direction = self.departures[i][1]
            k = count[direction] = count.get(direction, -1) + 1
            name = self.schedules[i].name if self.schedules else ""
            ids[i] = name or f"{direction}_{k:03d}"
        return tuple(ids)

    def shift_s(self, direction: str) -> float:
        """How far after k * headway_s train k of ``direction`` departs."""
        offset_s = 0.0 if direction == self.directions[0] else self.offset_s
        return offset_s + dict(self.phases).get(direction, 0.0) * self.headway_s

    def __repr__(self) -> str:
        hidden = {"offset_s"} if self.offset_s == 0.0 else set()
        hidden |= set() if self.phases else {"phases"}
        hidden |= set() if self.priorities else {"priorities"}
        hidden |= set() if self.schedules else {"schedules"}
        return repr_without(self, hidden | ({"layover_s"} if self.layover_s is None else set()))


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
    adhesion: AdhesionSetup | None = None
    record_trajectories: bool = False  # every train's position and speeds every step
    user_line: UserLine | None = None  # a user network; ``corridor`` then only stands in
    # the train mix: train k of a direction is train_types[k % len]; () = ``stock`` alone
    train_types: tuple[RollingStock, ...] = ()
    train_sbds: tuple[Ieee1698Parameters, ...] = ()  # each type's worst-case SBD parameters
    ptc: PtcSetup | None = None  # PTC freight operation ([ptc]): air brakes, engineer, PTC

    @property
    def mix(self) -> tuple[RollingStock, ...]:
        """The trains of the timetable in their repeating order."""
        return self.train_types or (self.stock,)

    @property
    def mix_sbds(self) -> tuple[Ieee1698Parameters, ...]:
        """Each train type's worst-case SBD parameters, in the order of ``mix``."""
        return self.train_sbds or (self.sbd,) * len(self.mix)

    @property
    def mas_mps(self) -> float:
        """The line's maximum authorised speed."""
        return self.user_line.mas_mps if self.user_line is not None else self.corridor.mas_mps




def built_network(spec: RunSpec) -> BuiltNetwork:
    """The SUMO network of a run: the user's files, or the generated (cached) corridor."""
    if spec.user_line is not None:
        return user_network(spec.user_line, check=False)
    return build_network(spec.corridor)
