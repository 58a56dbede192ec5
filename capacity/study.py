"""The study file (TOML): what to simulate and what to report.

Validated with pydantic so that every error names the file, the key path and the problem;
all values are SI (names carry the unit).  ``load_study`` is the only entry point; it
raises :class:`capacity.errors.StudyError` for anything a user can get wrong.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from capacity.errors import StudyError

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]

QUICKSTART = Path(__file__).resolve().parent.parent / "studies" / "quickstart.toml"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class NetworkConfig(_Strict):
    """A built-in corridor; ``lrt-line`` is the dissertation's 15-mile LRT line (Appendix C)."""

    name: Literal["lrt-line"] = "lrt-line"
    n_stations: Annotated[int, Field(ge=2)] = 16
    station_spacing_m: PositiveFloat = 1609.344
    mas_mps: PositiveFloat = 22.352
    entry_track_m: PositiveFloat = 400.0
    exit_track_m: PositiveFloat = 2500.0


class StockConfig(_Strict):
    name: Literal["lrv"] = "lrv"
    length_m: PositiveFloat = 243.84
    service_decel_mps2: PositiveFloat | None = None


class SbdConfig(_Strict):
    """IEEE 1698 parameter overrides (defaults: 001_0580496f3dee73eb.txt §3.2)."""

    overspeed_mps: NonNegativeFloat | None = None
    reaction_time_s: NonNegativeFloat | None = None
    runaway_accel_mps2: NonNegativeFloat | None = None
    runaway_time_s: NonNegativeFloat | None = None
    propulsion_removal_s: NonNegativeFloat | None = None
    dead_time_s: NonNegativeFloat | None = None
    build_up_s: NonNegativeFloat | None = None
    build_up_fraction: Annotated[float, Field(gt=0, le=1)] | None = None
    brake_rate_mps2: PositiveFloat | None = None
    overhang_m: NonNegativeFloat | None = None

    def overrides(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


class TimetableConfig(_Strict):
    headway_s: PositiveFloat = 180.0
    trains_per_direction: Annotated[int, Field(ge=1)] = 8
    dwell_s: NonNegativeFloat = 30.0
    directions: tuple[Literal["up", "down"], ...] = ("up", "down")
    stop_at_stations: bool = True


class FixedBlockConfig(_Strict):
    type: Literal["fixed-block"]
    label: str | None = None
    aspects: Literal[2, 3, 4] = 3
    block_length_m: PositiveFloat | None = None
    signal_positions_m: tuple[NonNegativeFloat, ...] | None = None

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


class MovingBlockConfig(_Strict):
    type: Literal["moving-block-worst-case"]
    label: str | None = None
    margin_m: NonNegativeFloat = 0.0


SchemeConfig = Annotated[FixedBlockConfig | MovingBlockConfig, Field(discriminator="type")]


class SweepConfig(_Strict):
    coarse_headways_s: tuple[PositiveFloat, ...] = (60.0, 90.0, 120.0, 180.0, 240.0, 360.0)
    resolution_s: PositiveFloat = 1.0
    tolerance: Annotated[float, Field(gt=0, lt=1)] = 0.02

    @field_validator("coarse_headways_s")
    @classmethod
    def _sorted(cls, headways_s: tuple[float, ...]) -> tuple[float, ...]:
        if len(headways_s) < 2:
            raise ValueError("needs at least two headways")
        if list(headways_s) != sorted(set(headways_s)):
            raise ValueError("must be strictly increasing")
        return headways_s


class SimulationConfig(_Strict):
    step_length_s: Annotated[float, Field(gt=0, le=5)] = 1.0
    seed: Annotated[int, Field(ge=0)] = 0
    speed_tolerance_mps: NonNegativeFloat = 0.05
    jobs: Annotated[int, Field(ge=1)] | None = None


class OutputConfig(_Strict):
    dir: str | None = None
    chart: str = "headway.png"


class Study(_Strict):
    name: str = "study"
    description: str = ""
    network: NetworkConfig = NetworkConfig()
    rolling_stock: StockConfig = StockConfig()
    sbd: SbdConfig = SbdConfig()
    timetable: TimetableConfig = TimetableConfig()
    schemes: Annotated[tuple[SchemeConfig, ...], Field(min_length=1)]
    sweep: SweepConfig = SweepConfig()
    simulation: SimulationConfig = SimulationConfig()
    outputs: OutputConfig = OutputConfig()


def scheme_label(scheme: FixedBlockConfig | MovingBlockConfig) -> str:
    return scheme.label or scheme.type


def _field_path(loc: tuple[int | str, ...]) -> str:
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif item not in ("fixed-block", "moving-block-worst-case") or not parts:
            parts.append(("." if parts else "") + item)
    return "".join(parts)


def _described(err: ErrorDetails) -> tuple[str, str]:
    """Field path and problem, with the offending value for unknown names."""
    field, problem = _field_path(err["loc"]), err["msg"].removeprefix("Value error, ")
    if err["type"] == "union_tag_invalid":
        return f"{field}.type", f"unknown scheme type {err['input'].get('type')!r}; " + (
            "expected one of 'fixed-block', 'moving-block-worst-case'")
    if err["type"] == "literal_error":
        return field, f"unknown value {err['input']!r}; {problem[0].lower()}{problem[1:]}"
    return field, problem


def load_study(path: Path) -> Study:
    """Read and validate a study file; any problem becomes one StudyError."""
    if not path.is_file():
        raise StudyError(str(path), "", "study file not found")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(str(path), "", f"malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(str(path), "", f"cannot read: {exc}") from None
    try:
        study = Study.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise StudyError(str(path), *_described(err)) from None
    _check_labels(path, study)
    return study


def _check_labels(path: Path, study: Study) -> None:
    labels = [scheme_label(s) for s in study.schemes]
    for i, label in enumerate(labels):
        if label in labels[:i]:
            raise StudyError(str(path), f"schemes[{i}].label", f"duplicate scheme {label!r}")
