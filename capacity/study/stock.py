"""The trains of a study file: ``[rolling_stock]``, ``[stocks.*]`` and their IEEE 1698 overrides.

A train is a library entry (capacity.model.stock.BUILT_IN_STOCK) with overrides, or a custom one;
``stock_from_config`` builds its capacity.model.stock.RollingStock, traction included
(capacity.model.traction; docs/models/traction.md).  ``SbdConfig`` is the study's ``[sbd]``
table and a train's own ``sbd`` on top of it.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Final, Literal

from pydantic import Field, model_validator

from capacity.model.stock import BUILT_IN_STOCK, RollingStock
from capacity.model.traction import DavisResistance, Traction, TractiveEffort, starting_effort_n
from capacity.study.etcs import EtcsConfig
from capacity.study.fields import (
    NonNegativeAcceleration,
    NonNegativeFloat,
    NonNegativeForce,
    NonNegativeMetres,
    NonNegativeSeconds,
    NonNegativeSpeed,
    PositiveAcceleration,
    PositiveForce,
    PositiveMass,
    PositiveMetres,
    PositivePower,
    StrictModel,
)


class SbdConfig(StrictModel):
    """IEEE 1698 parameter overrides (defaults: Thurston 2012 §3.2)."""

    overspeed_mps: NonNegativeSpeed | None = None
    reaction_time_s: NonNegativeSeconds | None = None
    runaway_accel_mps2: NonNegativeAcceleration | None = None
    runaway_time_s: NonNegativeSeconds | None = None
    propulsion_removal_s: NonNegativeSeconds | None = None
    dead_time_s: NonNegativeSeconds | None = None
    build_up_s: NonNegativeSeconds | None = None
    build_up_fraction: Annotated[float, Field(gt=0, le=1)] | None = None
    brake_rate_mps2: PositiveAcceleration | None = None
    overhang_m: NonNegativeMetres | None = None

    def overrides(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


StockName = Literal[
    "lrv", "emu", "unit-freight", "unit-aluminum-coal", "manifest-freight",
    "intermodal-freight", "custom",
]
STOCK_FIELDS: Final = (
    "length_m", "max_accel_mps2", "service_decel_mps2", "emergency_decel_mps2", "mass_kg",
)
#: The traction keys (capacity.model.traction): a custom train gives all but the starting
#: effort, or none of them.
TRACTION_FIELDS: Final = (
    "max_power_w", "starting_tractive_effort_n", "davis_a_n", "davis_b_n_per_mps",
    "davis_c_n_per_mps_sq", "rotating_mass_factor",
)
DERIVED_START: Final = "starting_tractive_effort_n"
RotatingMassFactor = Annotated[float, Field(ge=1, allow_inf_nan=False)]


class StockConfig(StrictModel):
    """A train of the library (capacity.model.stock.BUILT_IN_STOCK), or ``name = "custom"``.

    A library train takes any of the five values as an override; the others come from the
    library, where a new length or service rate also changes what follows from it (cars and
    mass, the emergency rate at least the service rate).  A custom train needs all five.
    After validation every value is filled in, so ``model_dump`` shows the train used.
    """

    name: StockName = "lrv"
    length_m: PositiveMetres | None = None
    max_accel_mps2: PositiveAcceleration | None = None
    service_decel_mps2: PositiveAcceleration | None = None
    emergency_decel_mps2: PositiveAcceleration | None = None
    mass_kg: PositiveMass | None = None
    # the rate its brakes guarantee (IEEE 1698 parts H+I, the SBD's braking): the library's,
    # or for a custom train its emergency rate unless given (capacity.study.sbd_sources)
    guaranteed_decel_mps2: PositiveAcceleration | None = None
    # traction (capacity.model.traction): power at the rail, the effort from a stand (passenger
    # stock: by default the one that gives max_accel_mps2 on level track), Davis resistance
    # R = A + B v + C v² and the rotating-mass factor
    max_power_w: PositivePower | None = None
    starting_tractive_effort_n: PositiveForce | None = None
    davis_a_n: NonNegativeForce | None = None
    davis_b_n_per_mps: NonNegativeFloat | None = None
    davis_c_n_per_mps_sq: NonNegativeFloat | None = None
    rotating_mass_factor: RotatingMassFactor | None = None
    # this train's IEEE 1698 overrides on top of the study's [sbd]: its on-board model under
    # moving-block-worst-case (a train mix can mix on-board models)
    sbd: SbdConfig | None = None
    # "etcs": the ETCS braking-curve supervision of the etcs table is the train's on-board
    # model in every scheme (capacity.etcs.onboard); passenger stock only
    supervision: Literal["sbd", "etcs"] = "sbd"
    etcs: EtcsConfig | None = None

    @model_validator(mode="after")
    def _etcs_table(self) -> StockConfig:
        if (self.supervision == "etcs") != (self.etcs is not None):
            raise ValueError('supervision = "etcs" and an etcs table go together')
        return self

    @model_validator(mode="after")
    def _fill_from_library(self) -> StockConfig:
        stock = stock_from_config(self)
        values = {f: getattr(stock, f) for f in STOCK_FIELDS} | traction_values(stock.traction)
        for field, value in values.items():
            if getattr(self, field) is None:
                # Filled in, not given: stays out of model_fields_set, so that a sweep point
                # rebuilt from what was given derives it again (capacity.study.axes).
                object.__setattr__(self, field, value)
        return self


def stock_from_config(config: StockConfig) -> RollingStock:
    """The train of ``[rolling_stock]``: a library entry with its overrides, or custom."""
    given = {f: getattr(config, f) for f in STOCK_FIELDS if getattr(config, f) is not None}
    if config.guaranteed_decel_mps2 is not None:
        given["guaranteed_decel_mps2"] = config.guaranteed_decel_mps2
    if config.name == "custom":
        missing = [f for f in STOCK_FIELDS if f not in given]
        if missing:
            raise ValueError(f"custom stock needs all of {', '.join(STOCK_FIELDS)}; "
                             f"missing {', '.join(missing)}")
        return _with_etcs(_with_traction(RollingStock("custom", **given), config), config)
    stock = BUILT_IN_STOCK[config.name](
        length_m=given.pop("length_m", None),
        service_decel_mps2=given.pop("service_decel_mps2", None))
    emergency = given.get("emergency_decel_mps2", stock.emergency_decel_mps2)
    if config.guaranteed_decel_mps2 is None and stock.guaranteed_decel_mps2 is not None:
        # a library train braking weaker in an emergency guarantees no more than that
        given["guaranteed_decel_mps2"] = min(stock.guaranteed_decel_mps2, emergency)
    return _with_etcs(_with_traction(dataclasses.replace(stock, **given), config), config)


def traction_values(traction: Traction | None) -> dict[str, float]:
    """A traction as the study's keys (none without one)."""
    if traction is None:
        return {}
    davis = traction.resistance
    return {"max_power_w": traction.effort.power_w,
            "starting_tractive_effort_n": traction.effort.starting_n,
            "davis_a_n": davis.a_n, "davis_b_n_per_mps": davis.b_n_per_mps,
            "davis_c_n_per_mps_sq": davis.c_n_per_mps_sq,
            "rotating_mass_factor": traction.rotating_mass_factor}


def _with_traction(stock: RollingStock, config: StockConfig) -> RollingStock:
    """The stock with the traction keys given on top of its own (a custom train: all of them
    but the starting effort, or none).  A passenger train's starting effort, unless given, is
    the one that gives its max_accel_mps2 from a stand on level track (k m a + R(0)), so that
    a new mass or acceleration carries through; a freight train's is its locomotives'."""
    given = {f: getattr(config, f) for f in TRACTION_FIELDS if getattr(config, f) is not None}
    if stock.traction is None and not given:
        return stock
    values = traction_values(stock.traction) | given
    needed = [f for f in TRACTION_FIELDS if f != DERIVED_START]
    missing = [f for f in needed if f not in values]
    if missing:
        raise ValueError(f"custom stock with traction needs all of {', '.join(needed)}; "
                         f"missing {', '.join(missing)}")
    davis = DavisResistance(values["davis_a_n"], values["davis_b_n_per_mps"],
                            values["davis_c_n_per_mps_sq"])
    k = values["rotating_mass_factor"]
    start_n = values.get(DERIVED_START)
    if start_n is None or (DERIVED_START not in given and stock.freight is None):
        start_n = starting_effort_n(stock.mass_kg, stock.max_accel_mps2, k, davis)
    traction = Traction(TractiveEffort(start_n, values["max_power_w"]), davis, k)
    return dataclasses.replace(stock, traction=traction)


def traction_warning(train: str, stock: RollingStock) -> str | None:
    """What ``validate`` and ``run`` say of a train without traction data (None: it has it)."""
    if stock.traction is not None:
        return None
    keys = ", ".join(f for f in TRACTION_FIELDS if f != DERIVED_START)
    return (f"train {train!r}: no traction data ({keys}): it accelerates at max_accel_mps2 "
            f"({stock.max_accel_mps2:g} m/s²) at every speed and grade, an assumption; give "
            "its tractive effort and Davis resistance")


def _with_etcs(stock: RollingStock, config: StockConfig) -> RollingStock:
    """The stock with its ETCS brake data; the vType's braking must cover its service curve."""
    if config.etcs is None:
        return stock
    if stock.freight is not None:
        raise ValueError("ETCS supervision is for passenger stock, not a freight consist")
    brakes = config.etcs.brakes()
    top = max(s.decel_mps2 for s in brakes.service.segments)
    if top > stock.emergency_decel_mps2:
        raise ValueError(f"etcs.service decel {top} m/s² exceeds the train's emergency_decel_mps2 "
                         f"{stock.emergency_decel_mps2:g} m/s² (its braking in SUMO)")
    return dataclasses.replace(stock, etcs=brakes)
