"""The ``[[schemes]]`` tables of a study file: one per signalling scheme to compare.

``type`` selects the table (pydantic's discriminator); :mod:`capacity.run.spec` resolves each
into a ``SchemePlan``.  Part of the study schema (:mod:`capacity.study.schema`).
"""

from __future__ import annotations

from typing import Annotated, Final, Literal

from pydantic import Field, field_validator, model_validator

from capacity.study.fields import (
    FileStem,
    NonNegativeMetres,
    NonNegativeSeconds,
    PositiveMetres,
    StrictModel,
)


class FixedBlockConfig(StrictModel):
    type: Literal["fixed-block"]
    label: FileStem | None = None
    aspects: Literal[2, 3, 4] = 3
    block_length_m: PositiveMetres | None = None
    signal_positions_m: tuple[NonNegativeMetres, ...] | None = None
    overlap_m: NonNegativeMetres = 0.0  # beyond a signal, free too before it may be approached
    route_setting_s: NonNegativeSeconds = 0.0  # a signal's route takes this long to set
    release: Literal["sectional", "route"] = "sectional"  # behind the tail, or whole routes

    @field_validator("signal_positions_m")
    @classmethod
    def _increasing(cls, positions_m: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if positions_m is not None and (
                len(positions_m) < 2 or list(positions_m) != sorted(set(positions_m))):
            raise ValueError("needs at least two strictly increasing positions")
        return positions_m

    @model_validator(mode="after")
    def _one_layout(self) -> FixedBlockConfig:
        if self.block_length_m is not None and self.signal_positions_m is not None:
            raise ValueError("give block_length_m or signal_positions_m, not both")
        return self


class MovingBlockConfig(StrictModel):
    type: Literal["moving-block-worst-case"]
    label: FileStem | None = None
    margin_m: NonNegativeMetres = 0.0


class MovingBlockStatisticalConfig(StrictModel):
    """Moving block whose SBD is the exceedance SBD of an SBD CONFIG file (``capacity sbd``)."""

    type: Literal["moving-block-statistical"]
    label: FileStem | None = None
    margin_m: NonNegativeMetres = 0.0
    sbd_config: str = "sbd/thurston_table2.toml"  # relative to the study file


class MovingBlockAdhesionConfig(StrictModel):
    """Moving block on estimated adhesion: parts H+I from the adhesion map ahead (ch. 6-7)."""

    type: Literal["moving-block-adhesion"]
    label: FileStem | None = None
    margin_m: NonNegativeMetres = 0.0
    sbd_config: str = "sbd/thurston_table5.toml"  # relative to the study file
    confirmations: Annotated[int, Field(ge=1)] = 2
    segment_m: PositiveMetres = 50.0
    rain_start_s: NonNegativeSeconds | None = None  # overrides [adhesion] rain_start_s


class MovingBlockPtcConfig(StrictModel):
    """Moving block for PTC freight ([ptc]): the MA is the tail of the train ahead less the
    margin, and each train's PTC penalty prediction plus target offset is its braking model."""

    type: Literal["moving-block-ptc"]
    label: FileStem | None = None
    margin_m: NonNegativeMetres = 0.0


class MovingBlockEtcsConfig(StrictModel):
    """Moving block for ETCS trains (``supervision = "etcs"``): the MA is the tail of the train
    ahead less the margin, and each train's ETCS supervision is its braking model."""

    type: Literal["moving-block-etcs"]
    label: FileStem | None = None
    margin_m: NonNegativeMetres = 0.0


AnySchemeConfig = (
    FixedBlockConfig
    | MovingBlockConfig
    | MovingBlockStatisticalConfig
    | MovingBlockAdhesionConfig
    | MovingBlockPtcConfig
    | MovingBlockEtcsConfig
)
SchemeConfig = Annotated[AnySchemeConfig, Field(discriminator="type")]


#: The keys only a fixed-block scheme takes: its signals, blocks and routes.
FIXED_BLOCK_KEYS: Final = frozenset(FixedBlockConfig.model_fields) - {"type", "label"}


def scheme_label(scheme: AnySchemeConfig) -> str:
    return scheme.label or scheme.type
