"""The trains of a study file: ``[rolling_stock]``, ``[stocks.*]`` and their IEEE 1698 overrides.

A train is a library entry (capacity.model.stock.BUILT_IN_STOCK) with overrides, or a custom one;
``stock_from_config`` builds its capacity.model.stock.RollingStock.  ``SbdConfig`` is the study's
``[sbd]`` table and a train's own ``sbd`` on top of it.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Final, Literal

from pydantic import Field, model_validator

from capacity.model.stock import BUILT_IN_STOCK, RollingStock
from capacity.study.etcs import EtcsConfig
from capacity.study.fields import (
    NonNegativeAcceleration,
    NonNegativeMetres,
    NonNegativeSeconds,
    NonNegativeSpeed,
    PositiveAcceleration,
    PositiveMass,
    PositiveMetres,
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
        for field in STOCK_FIELDS:
            if getattr(self, field) is None:
                # Filled in, not given: stays out of model_fields_set, so that a sweep point
                # rebuilt from what was given derives it again (capacity.study.axes).
                object.__setattr__(self, field, getattr(stock, field))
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
        return _with_etcs(RollingStock("custom", **given), config)
    stock = BUILT_IN_STOCK[config.name](
        length_m=given.pop("length_m", None),
        service_decel_mps2=given.pop("service_decel_mps2", None))
    emergency = given.get("emergency_decel_mps2", stock.emergency_decel_mps2)
    if config.guaranteed_decel_mps2 is None and stock.guaranteed_decel_mps2 is not None:
        # a library train braking weaker in an emergency guarantees no more than that
        given["guaranteed_decel_mps2"] = min(stock.guaranteed_decel_mps2, emergency)
    return _with_etcs(dataclasses.replace(stock, **given), config)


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
