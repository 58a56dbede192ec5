"""The study file (TOML): what to simulate and what to report.

Validated with pydantic so that every error names the file, the key path and the problem.
Names carry the SI unit (``_m``, ``_s``, ``_mps``, ``_mps2``, ``_kg``); a value is a plain SI
number or a string with its unit, "50 mph", "3530 ft" (:mod:`capacity.core.quantities`).
``capacity.study.load.load_study`` is the only entry point; it raises
:class:`capacity.core.errors.StudyError` for
anything a user can get wrong, including every point of ``[sweep] axes``
(:mod:`capacity.study.axes`).  The tables of the trains are in :mod:`capacity.study.stock`,
``[adhesion]`` in :mod:`capacity.study.adhesion`, ``[ptc]`` in :mod:`capacity.study.ptc`, the
``[[schemes]]`` in :mod:`capacity.study.schemes`, their field types in
:mod:`capacity.study.fields`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Annotated, Any, Final, Literal

from pydantic import (
    Field,
    StrictInt,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from capacity.core.quantities import Metres, Seconds
from capacity.core.validation import described_error as generic_error
from capacity.core.validation import field_path
from capacity.model.schemes import PTC_SCHEME_TYPES, SCHEME_TYPES, SchemeKind
from capacity.model.stock import BUILT_IN_STOCK, RollingStock
from capacity.study.adhesion import AdhesionConfig
from capacity.study.fields import (
    MAX_SEED,
    ChartFile,
    FileStem,
    NonNegativeMetres,
    NonNegativeSeconds,
    NonNegativeSpeed,
    PositiveMetres,
    PositiveSeconds,
    PositiveSpeed,
    StrictModel,
)
from capacity.study.ptc import PtcConfig
from capacity.study.sbd_sources import TrainSbd, train_sbd
from capacity.study.schemes import FIXED_BLOCK_KEYS, SchemeConfig
from capacity.study.search import (
    DEFAULT_OFFSETS,
    Offsets,
    ScanHeadways,
    ScanRangeKey,
    SearchName,
    scan_grid_s,
)
from capacity.study.stock import SbdConfig, StockConfig, stock_from_config

#: The shortest simulation step: below it SUMO's time arithmetic breaks down (its times are
#: kept in milliseconds), and a real study never needs it.
MIN_STEP_S: Final = 0.01
#: The most trains a direction runs: a day of trains every 90 s, far beyond any study's need
#: for a headway, and a bound on how long one run may take.
MAX_TRAINS_PER_DIRECTION: Final = 1000


class NetworkConfig(StrictModel):
    """The line: the built-in corridor generator (``lrt-line``: the dissertation's 15-mile LRT
    line, Appendix C, plus any sections below), or a user network (``name = "user"`` and
    ``folder``: a SUMO net, its trainStops and a line.toml, networks.user)."""

    name: Literal["lrt-line", "user"] = "lrt-line"
    folder: str | None = None  # name = "user": the network folder (or its line.toml)
    n_stations: Annotated[int, Field(ge=2)] = 16
    station_spacing_m: PositiveMetres = 1609.344
    mas_mps: PositiveSpeed = 22.352
    entry_track_m: PositiveMetres = 400.0
    exit_track_m: PositiveMetres = 2500.0
    # every platform of the generated line (a user network's come from its trainStops)
    platform_length_m: PositiveMetres = 250.0
    # line generator sections (networks.corridor.CorridorSpec), chainage from the first station
    speed_limits: tuple[tuple[NonNegativeMetres, PositiveMetres, PositiveSpeed], ...] = ()
    gradients: tuple[tuple[NonNegativeMetres, PositiveMetres, float], ...] = ()
    curves: tuple[tuple[NonNegativeMetres, PositiveMetres, Metres], ...] = ()  # radius, + left
    station_positions_m: tuple[NonNegativeMetres, ...] | None = None  # instead of the spacing
    station_dwell_s: tuple[NonNegativeSeconds, ...] | None = None  # per station, geographic
    # single-track intervals [start_m, end_m]; the gaps between are passing loops (networks.lrt)
    single_track_m: tuple[tuple[NonNegativeMetres, PositiveMetres], ...] = ()
    # a branch joining the trunk (networks.branch): the junction's chainage, the branch's
    # stations from the junction along it, "flat" (default) or "flyover"
    branch_junction_m: NonNegativeMetres | None = None
    branch_station_positions_m: tuple[PositiveMetres, ...] = ()
    branch_junction: Literal["flat", "flyover"] | None = None
    # the far end (networks.terminal): "none" (trains run off an exit track) or "scissors"
    # (stub platforms behind a scissors crossover) or "tail_track" (a tail track beyond the
    # platforms): there every up train turns back as a down train
    terminal: Literal["none", "scissors", "tail_track"] = "none"
    buffer_overrun_m: PositiveMetres = 50.0  # terminal: stopping point to buffer stop

    @model_validator(mode="after")
    def _user_folder(self) -> NetworkConfig:
        if (self.name == "user") != (self.folder is not None):
            raise ValueError('a user network needs name = "user" and folder, together')
        return self


#: A route (direction) of the network the trains run, as the network names it.
RouteName = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$", max_length=64)]


class StopTimeConfig(StrictModel):
    """A given train's schedule at one of its stops after its first (a trainStop id of its
    direction): scheduled arrival, scheduled departure (it does not leave before), least dwell
    (default: the line's)."""

    stop: Annotated[str, Field(min_length=1)]
    arrival_s: NonNegativeSeconds | None = None
    until_s: NonNegativeSeconds | None = None
    dwell_s: NonNegativeSeconds | None = None

    @model_validator(mode="after")
    def _in_order(self) -> StopTimeConfig:
        if self.arrival_s is not None and self.until_s is not None and (
                self.until_s < self.arrival_s):
            raise ValueError(f"{self.stop}: until_s is before arrival_s")
        return self


class DepartureConfig(StrictModel):
    """One train of a given timetable: when it leaves its first station, which way, which train;
    optionally its name and its schedule at its later stops (capacity.study.route_timetable
    writes these from a SUMO route file)."""

    time_s: NonNegativeSeconds
    direction: RouteName
    train: str = "rolling_stock"  # as in mix: "rolling_stock", a [stocks] key or a library name
    name: Annotated[str, Field(min_length=1, max_length=128)] | None = None  # in the tables
    stops: tuple[StopTimeConfig, ...] = ()  # its stops after its first, in running order


class TimetableConfig(StrictModel):
    """The traffic; ``headway_s`` is only a default, the sweep searches the headway itself."""

    headway_s: PositiveSeconds = 180.0
    trains_per_direction: Annotated[int, Field(ge=1, le=MAX_TRAINS_PER_DIRECTION)] = 8
    dwell_s: NonNegativeSeconds = 30.0
    # the routes trains run (up, down; with a branch also branch_up, branch_down; a user
    # network: its line.toml's directions), each a service every headway
    directions: Annotated[tuple[RouteName, ...], Field(min_length=1)] = ("up", "down")
    # a service's departures shifted by this fraction of the headway (the pattern)
    phases: dict[RouteName, Annotated[float, Field(ge=0.0, lt=1.0)]] = Field(
        default_factory=dict)
    stop_at_stations: bool = True
    # train mix: the k-th train of a direction is mix[k % len(mix)]; an entry is
    # "rolling_stock" (the study's train), a key of [stocks], or a library train's name
    mix: tuple[str, ...] = ()
    # a given timetable instead of the headway search: evaluated as it stands
    departures: tuple[DepartureConfig, ...] = ()
    # or a SUMO route file (.rou.xml, relative to the study file) as the given timetable, its
    # vTypes mapped to trains (capacity.study.route_timetable): read into departures on loading
    route_file: Annotated[str, Field(min_length=1)] | None = None
    route_file_types: dict[str, str] = Field(default_factory=dict)
    # a route's trains go before others' where both claim track at once (higher first; 0)
    priorities: dict[RouteName, int] = Field(default_factory=dict)
    # at a terminal: the least time from a train's arrival to its leaving as the next service
    # (alighting, the driver changing ends, boarding); required with network.terminal
    layover_s: NonNegativeSeconds | None = None

    @model_validator(mode="after")
    def _departures_or_mix(self) -> TimetableConfig:
        if self.departures and self.mix:
            raise ValueError("give departures (each names its train) or mix, not both")
        for i, d in enumerate(self.departures):
            if d.direction not in self.directions:
                raise ValueError(f"departures[{i}]: direction {d.direction!r} is not one of "
                                 f"directions {list(self.directions)}")
        self._check_given()
        if len(set(self.directions)) != len(self.directions):
            raise ValueError(f"directions: each route once, not {list(self.directions)}")
        for key in ("phases", "priorities"):
            if unknown := sorted(set(getattr(self, key)) - set(self.directions)):
                raise ValueError(f"{key}: {unknown} are not among directions "
                                 f"{list(self.directions)}")
        return self

    def _check_given(self) -> None:
        """Named trains (all or none, distinct), schedules only where trains stop, a route
        file's types only with one, and no mix beside a route file."""
        names = [d.name for d in self.departures if d.name is not None]
        if names and len(names) != len(self.departures):
            raise ValueError("departures: name every train or none")
        if len(set(names)) != len(names):
            raise ValueError(f"departures: train names must be distinct, not {names}")
        if not self.stop_at_stations and any(d.stops for d in self.departures):
            raise ValueError("departures: stops need stop_at_stations = true")
        if self.route_file is not None and self.mix:
            raise ValueError("route_file names each train's type: no mix with it")
        if self.route_file_types and self.route_file is None:
            raise ValueError("route_file_types maps a route_file's vTypes: give route_file")


Seed = Annotated[StrictInt, Field(ge=0, le=MAX_SEED)]


class SweepConfig(StrictModel):
    """The headway search of every scheme, at every point of ``axes`` x ``seeds``.

    ``axes`` maps a key path of the study ("network.mas_mps", "schemes[0].block_length_m") to
    the values it takes, each written as it would be at that key; ``seeds`` (default: the
    ``[simulation] seed``) repeats every point with each seed (capacity.study.axes).
    ``search`` is the bisection on ``coarse_headways_s`` or the scan of headways x ``offsets``
    (capacity.study.search).
    """

    coarse_headways_s: tuple[PositiveSeconds, ...] = (60.0, 90.0, 120.0, 180.0, 240.0, 360.0)
    resolution_s: PositiveSeconds = 1.0
    tolerance: Annotated[float, Field(gt=0, lt=1)] = 0.02
    search: SearchName = "bisection"
    scan_headways_s: ScanHeadways = None
    scan_from_s: ScanRangeKey = None
    scan_to_s: ScanRangeKey = None
    scan_step_s: ScanRangeKey = None
    offsets: Offsets = DEFAULT_OFFSETS
    axes: dict[str, tuple[Any, ...]] = Field(default_factory=dict)
    seeds: Annotated[tuple[Seed, ...], Field(min_length=1)] | None = None

    @field_validator("axes", mode="before")
    @classmethod
    def _flat(cls, axes: object) -> object:
        """TOML dotted keys (``network.mas_mps = [...]`` unquoted) nest: join them again."""
        return _flat_axes(axes) if isinstance(axes, Mapping) else axes

    @field_validator("seeds")
    @classmethod
    def _distinct(cls, seeds: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if seeds is not None and len(set(seeds)) != len(seeds):
            raise ValueError("seeds must be distinct")
        return seeds

    @field_validator("coarse_headways_s")
    @classmethod
    def _sorted(cls, headways_s: tuple[float, ...]) -> tuple[float, ...]:
        if len(headways_s) < 2:
            raise ValueError("needs at least two headways")
        if list(headways_s) != sorted(set(headways_s)):
            raise ValueError("must be strictly increasing")
        return headways_s

    def scan_grid_s(self) -> tuple[float, ...]:
        """The scan's headways (``search = "scan"``)."""
        return scan_grid_s(self.scan_headways_s, self.scan_from_s, self.scan_to_s,
                           self.scan_step_s)


def _flat_axes(axes: Mapping[Any, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, values in axes.items():
        path = f"{prefix}{key}"
        flat.update(_flat_axes(values, f"{path}.") if isinstance(values, Mapping)
                    else {path: values})
    return flat


class SimulationConfig(StrictModel):
    step_length_s: Annotated[Seconds, Field(ge=MIN_STEP_S, le=5)] = 1.0
    seed: Annotated[StrictInt, Field(ge=0, le=MAX_SEED)] = 0
    speed_tolerance_mps: NonNegativeSpeed = 0.05
    jobs: Annotated[int, Field(ge=1)] | None = None


class OutputConfig(StrictModel):
    dir: str | None = None
    chart: ChartFile = "headway.png"  # a file name in the output folder


class Study(StrictModel):
    name: FileStem = "study"  # the default output folder out/<name>
    description: str = ""
    network: NetworkConfig = NetworkConfig()
    rolling_stock: StockConfig = StockConfig()
    stocks: dict[str, StockConfig] = Field(default_factory=dict)  # more trains for the mix
    sbd: SbdConfig = SbdConfig()
    timetable: TimetableConfig = TimetableConfig()
    schemes: Annotated[tuple[SchemeConfig, ...], Field(min_length=1)]
    adhesion: AdhesionConfig | None = None
    ptc: PtcConfig | None = None
    sweep: SweepConfig = SweepConfig()
    simulation: SimulationConfig = SimulationConfig()
    outputs: OutputConfig = OutputConfig()

    @property
    def _train_names(self) -> tuple[str, ...]:
        """The mix, or the distinct trains of the given departures in order of appearance."""
        if self.timetable.departures:
            return tuple(dict.fromkeys(d.train for d in self.timetable.departures))
        return self.timetable.mix

    @model_validator(mode="after")
    def _mix_known(self) -> Study:
        for i, name in enumerate(self._train_names):
            if not self.is_train_name(name):
                raise ValueError(f"timetable.mix[{i}]: unknown train {name!r}; use "
                                 "'rolling_stock', a [stocks] key or a library train")
        for vtype, name in self.timetable.route_file_types.items():
            if not self.is_train_name(name):
                raise ValueError(f"timetable.route_file_types.{vtype}: unknown train {name!r}; "
                                 "use 'rolling_stock', a [stocks] key or a library train")
        return self

    def is_train_name(self, name: str) -> bool:
        """Whether ``name`` names a train as mix does: "rolling_stock", a [stocks] key, a
        library train."""
        return name == "rolling_stock" or name in self.stocks or name in BUILT_IN_STOCK

    @model_validator(mode="after")
    def _etcs_consistent(self) -> Study:
        etcs = [stock.etcs is not None for stock in self.train_types()]
        for i, scheme in enumerate(self.schemes):
            if SchemeKind(scheme.type).traits.needs_etcs_trains and not all(etcs):
                raise ValueError(f"schemes[{i}]: moving-block-etcs needs every train with "
                                 'supervision = "etcs"')
        return self

    @model_validator(mode="after")
    def _ptc_consistent(self) -> Study:
        for i, scheme in enumerate(self.schemes):
            if SchemeKind(scheme.type).traits.needs_ptc and self.ptc is None:
                raise ValueError(f"schemes[{i}]: moving-block-ptc needs a [ptc] table")
            if self.ptc is not None and not SchemeKind(scheme.type).traits.with_ptc:
                raise ValueError(f"schemes[{i}]: a study with [ptc] runs "
                                 f"{' or '.join(PTC_SCHEME_TYPES)}, not {scheme.type}")
        if self.ptc is None:
            return self
        if self.adhesion is not None:
            raise ValueError("[ptc] and [adhesion] cannot be combined")
        if self.timetable.stop_at_stations:
            raise ValueError("[ptc]: freight trains run through; set timetable."
                             "stop_at_stations = false")
        for name, stock in zip(self._train_names or ("rolling_stock",), self.train_types(),
                               strict=True):
            if stock.freight is None:
                raise ValueError(f"[ptc]: train {name!r} ({stock.name}) is not a freight train "
                                 "of the library")
        return self

    def train_configs(self) -> tuple[StockConfig, ...]:
        """The mix's train entries in order (the study's train alone without a mix)."""
        def config(name: str) -> StockConfig:
            if name == "rolling_stock":
                return self.rolling_stock
            if name in self.stocks:
                return self.stocks[name]
            return StockConfig.model_validate({"name": name})
        return tuple(config(n) for n in self._train_names) or (self.rolling_stock,)

    def train_types(self) -> tuple[RollingStock, ...]:
        """The mix's trains in order (the study's train alone without a mix), each named as
        the mix names it (a [stocks] key, a library name, or the study train's own name)."""
        names = self._train_names or ("rolling_stock",)
        return tuple(
            dataclasses.replace(stock_from_config(c), name=n)
            if n != "rolling_stock" else stock_from_config(c)
            for n, c in zip(names, self.train_configs(), strict=True)
        )

    def train_sbds(self) -> tuple[TrainSbd, ...]:
        """Each mix entry's IEEE 1698 parameters with their sources: from the train, then
        the study's [sbd], then the train's own (capacity.study.sbd_sources)."""
        base = self.sbd.overrides()
        return tuple(train_sbd(stock, base, c.sbd.overrides() if c.sbd else None, c.name)
                     for stock, c in zip(self.train_types(), self.train_configs(), strict=True))


def described_error(err: ErrorDetails) -> tuple[str, str]:
    """Field path and problem (capacity.core.validation), an unknown scheme type named, and a
    fixed-block key given to another scheme said so."""
    loc = err["loc"]
    if err["type"] == "union_tag_invalid":
        return f"{field_path(loc, SCHEME_TYPES)}.type", (
            f"unknown scheme type {err['input'].get('type')!r}; expected one of "
            + ", ".join(repr(t) for t in SCHEME_TYPES))
    if (err["type"] == "extra_forbidden" and len(loc) == 4 and loc[0] == "schemes"
            and loc[-1] in FIXED_BLOCK_KEYS):
        return field_path(loc, SCHEME_TYPES), (
            f"only a fixed-block scheme takes {loc[-1]}; {loc[2]} has no signals or routes")
    return generic_error(err, SCHEME_TYPES)
