"""The ``capacity sbd`` CONFIG file (TOML): a statistical SBD study, Thurston ch. 4-7.

All references are to Thurston 2012.  The file gives the IEEE 1698 worst-case values
(``[parts]``, §3.2) of the train it names (``train``, the LRV by default), the safety target
(``[safety]``, ch. 4), the discrete distributions that replace some worst-case values
(``[distributions]``, §5.2-5.3) and, optionally, braking from adhesion known ahead
(``[distributions.braking]``, §6.7, Table 4).  Values carry the US units of the dissertation
in their key names; they are converted to SI here, once.

Validated with pydantic, so that every error names the file, the key path and the problem;
``load_sbd_study`` is the only entry point and raises :class:`capacity.core.errors.StudyError` for
anything a user can get wrong, including the library's own ``ValueError``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Final, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    StrictInt,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from capacity.adhesion.braking import MAX_GAUSSIAN_OFFSETS, OffsetDistribution
from capacity.braking.exceedance import MIN_TARGET, Grid
from capacity.braking.ieee1698 import Ieee1698Parameters
from capacity.braking.safety import Operations, SafetyTarget, safety_target
from capacity.braking.statistical import AdhesionBraking, Factor, StatisticalSbdModel
from capacity.core.errors import StudyError
from capacity.core.toml_input import read_toml
from capacity.core.units import ft_to_m, mph_to_mps, mphps_to_mps2
from capacity.core.validation import described_error

#: §3.2: "a maximum authorized speed of 50 mph" for the LRT example.
DEFAULT_MAS_MPH: Final = 50.0
#: Gaussian offsets (§6.7, Figure 43) are cut where the tail left out is target / this.
GAUSSIAN_TAIL_DIVISOR: Final = 10.0

_OPS: Final = Operations()
_GRID: Final = Grid()

Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(strict=True, gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(strict=True, ge=0, allow_inf_nan=False)]
Probability = Annotated[float, Field(strict=True, ge=0, le=1, allow_inf_nan=False)]
Fraction = Annotated[float, Field(strict=True, gt=0, le=1, allow_inf_nan=False)]
FinitePairs = Annotated[tuple[tuple[Finite, Probability], ...], Field(min_length=1)]
PositivePairs = Annotated[tuple[tuple[PositiveFloat, Probability], ...], Field(min_length=1)]
NonNegativePairs = Annotated[
    tuple[tuple[NonNegativeFloat, Probability], ...], Field(min_length=1)
]
FlagPairs = Annotated[tuple[tuple[StrictBool, Probability], ...], Field(min_length=1)]

_UNION_TAGS: Final = ("number", "pairs")


def _number_or_pairs(value: Any) -> str:
    return "pairs" if isinstance(value, list | tuple) else "number"


MuConfig = Annotated[
    Annotated[PositiveFloat, Tag("number")] | Annotated[PositivePairs, Tag("pairs")],
    Discriminator(_number_or_pairs),
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PartsConfig(_Strict):
    """IEEE 1698 worst-case values, §3.2; None keeps the Ieee1698Parameters default."""

    mas_mph: PositiveFloat = DEFAULT_MAS_MPH
    overspeed_mph: NonNegativeFloat | None = None  # A [3 mph]
    reaction_s: NonNegativeFloat | None = None  # C [8 s]
    runaway_mphps: NonNegativeFloat | None = None  # D, E [2 mphps]
    runaway_s: NonNegativeFloat | None = None  # D [1 s]
    propulsion_removal_s: NonNegativeFloat | None = None  # E [1 s]
    dead_time_s: NonNegativeFloat | None = None  # F [1 s]
    brake_build_up_s: NonNegativeFloat | None = None  # G [1 s]
    brake_build_up_fraction: Fraction | None = None  # G [50 % of the full rate]
    brake_rate_mphps: PositiveFloat | None = None  # H+I [0.88 mphps]
    overhang_ft: NonNegativeFloat | None = None  # J [15 ft]


class OperationsConfig(_Strict):
    """capacity.braking.safety.Operations, §4.2; defaults are the LRT example (target 5.0e-10)."""

    hours_per_day: Annotated[float, Field(strict=True, gt=0, le=24)] = _OPS.hours_per_day
    headway_min: PositiveFloat = _OPS.headway_min
    passengers_per_train: PositiveFloat = _OPS.passengers_per_train
    passengers_per_fatality: PositiveFloat = _OPS.passengers_per_fatality
    line_length_mi: PositiveFloat = _OPS.line_length_mi
    stop_spacing_mi: PositiveFloat = _OPS.stop_spacing_mi
    critical_brake_applications_per_trip: PositiveFloat | None = None
    days_per_year: PositiveFloat = _OPS.days_per_year
    directions: Annotated[StrictInt, Field(ge=1)] = _OPS.directions


class SafetyConfig(_Strict):
    """Eqs (7)-(8): the target itself, or the service pattern ch. 4 derives it from."""

    target_probability: Annotated[float, Field(strict=True, ge=MIN_TARGET, lt=1)] | None = None
    operations: OperationsConfig | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> SafetyConfig:
        if (self.target_probability is None) == (self.operations is None):
            raise ValueError(
                "give exactly one of target_probability and [safety.operations], "
                + ("not both" if self.operations is not None else "got neither")
            )
        return self


class BrakingConfig(_Strict):
    """Parts H+I from adhesion known ahead, §6.7 Table 4 and ch. 7 Table 5."""

    mu: MuConfig
    build_up_rate_mphps: PositiveFloat  # the full rate; part G brakes at its fraction
    offsets_ft: FinitePairs | None = None
    gaussian_sigma_ft: PositiveFloat | None = None
    gaussian_step_ft: PositiveFloat | None = None
    cumulative: StrictBool = False
    formula: Literal["hay", "kinetic"] = "hay"

    @model_validator(mode="after")
    def _one_offset_form(self) -> BrakingConfig:
        gaussian = (self.gaussian_sigma_ft, self.gaussian_step_ft)
        if self.offsets_ft is not None and any(g is not None for g in gaussian):
            raise ValueError("give offsets_ft or gaussian_sigma_ft + gaussian_step_ft, not both")
        if self.offsets_ft is None and None in gaussian:
            raise ValueError("needs offsets_ft, or both gaussian_sigma_ft and gaussian_step_ft")
        if self.cumulative and self.offsets_ft is None:
            raise ValueError("cumulative applies to offsets_ft only")
        return self


class DistributionsConfig(_Strict):
    """Discrete distributions, each a list of [value, probability], §5.2 (Figures 23-26)."""

    entry_speed_mph: NonNegativePairs | None = None
    reaction_s: NonNegativePairs | None = None
    runaway: FlagPairs | None = None
    runaway_mphps: NonNegativePairs | None = None
    runaway_s: NonNegativePairs | None = None
    propulsion_removal_s: NonNegativePairs | None = None
    dead_time_s: NonNegativePairs | None = None
    brake_build_up_s: NonNegativePairs | None = None
    brake_rate_mphps: PositivePairs | None = None
    overhang_ft: NonNegativePairs | None = None
    braking: BrakingConfig | None = None

    @field_validator("runaway_mphps")
    @classmethod
    def _one_runaway(cls, pairs: Any, info: ValidationInfo) -> Any:
        if info.data.get("runaway") is not None:
            raise ValueError("give runaway or runaway_mphps, not both")
        return pairs

    @field_validator("braking")
    @classmethod
    def _braking_replaces_rate(cls, braking: Any, info: ValidationInfo) -> Any:
        if info.data.get("brake_rate_mphps") is not None:
            raise ValueError("adhesion braking replaces the brake_rate_mphps distribution; "
                             "give one of them")
        return braking


class GridConfig(_Strict):
    """capacity.braking.exceedance.Grid: the resolution of the exceedance rule."""

    speed_step_mps: PositiveFloat = _GRID.speed_step_mps
    distance_step_m: PositiveFloat = _GRID.distance_step_m


class SbdFile(_Strict):
    """The whole CONFIG file; only [safety] is required."""

    name: str | None = None  # default: the file's stem
    description: str = ""
    train: str = "lrv"  # the train [parts] and [distributions] describe (§3.2's: the LRV)
    parts: PartsConfig = PartsConfig()
    safety: SafetyConfig
    distributions: DistributionsConfig = DistributionsConfig()
    grid: GridConfig = GridConfig()


@dataclass(frozen=True, slots=True)
class SbdStudy:
    """A resolved CONFIG: the statistical model at the MAS and the target it must meet (SI).

    ``factor_keys``: each factor's CONFIG key; ``train``, ``parts_given``: the train the values
    describe, the parameters [parts] gives (what a study's trains take: statistical_sources).
    """

    name: str
    model: StatisticalSbdModel
    speed_mps: float
    target_probability: float
    safety: SafetyTarget | None
    grid: Grid
    factor_keys: tuple[tuple[str, str], ...] = ()
    description: str = ""
    train: str = "lrv"
    parts_given: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0.0):
            raise ValueError(f"speed_mps must be finite and > 0, got {self.speed_mps!r}")
        if not MIN_TARGET <= self.target_probability < 1.0:
            raise ValueError(f"target_probability must be in [{MIN_TARGET}, 1), "
                             f"got {self.target_probability!r}")
        if self.safety is not None and self.safety.target_probability != self.target_probability:
            raise ValueError("target_probability must be the safety target's")

    @property
    def worst_case(self) -> Ieee1698Parameters:
        """The IEEE 1698 worst-case parameters, [parts] (the conventional SBD)."""
        return self.model.base


def load_sbd_study(path: Path) -> SbdStudy:
    """Read and validate a CONFIG file; any problem becomes one StudyError."""
    config = _validated(path, read_toml(path, "config"))
    base = _base_parameters(path, config.parts)
    target, safety = _target(path, config.safety)
    keyed = _factors(path, config, base, target)
    adhesion = _adhesion(config.distributions.braking)
    try:
        model = StatisticalSbdModel(base, tuple(f for _key, f in keyed), adhesion)
    except ValueError as exc:
        raise StudyError(str(path), "distributions", str(exc)) from None
    return SbdStudy(
        name=config.name or path.stem,
        model=model,
        speed_mps=mph_to_mps(config.parts.mas_mph),
        target_probability=target,
        safety=safety,
        grid=Grid(config.grid.speed_step_mps, config.grid.distance_step_m),
        factor_keys=tuple((f.name, key) for key, f in keyed),
        description=config.description,
        train=config.train,
        parts_given=frozenset(_PART_FIELDS[k][0] for k in config.parts.model_fields_set
                              if k != "mas_mph"),
    )


def _validated(path: Path, raw: dict[str, Any]) -> SbdFile:
    try:
        return SbdFile.model_validate(raw)
    except ValidationError as exc:
        raise StudyError(str(path), *_described(exc.errors()[0])) from None


def _described(err: ErrorDetails) -> tuple[str, str]:
    """Key path and problem in the CONFIG's words: lists, [value, probability] entries."""
    loc = tuple(item for item in err["loc"] if item not in _UNION_TAGS)
    if err["type"] == "missing" and len(loc) >= 2 and isinstance(loc[-1], int):
        loc = loc[:-1]  # [value] without its probability: name the entry
    if err["type"] in ("missing", "too_long") and loc and isinstance(loc[-1], int):
        field, _problem = described_error({**err, "loc": loc})
        return field, "each entry must be [value, probability]"
    field, problem = described_error({**err, "loc": loc})
    return field, problem.replace("Tuple should", "List should")


#: [parts] key -> (Ieee1698Parameters field, conversion to SI).
_PART_FIELDS: Final[dict[str, tuple[str, Callable[[float], float]]]] = {
    "overspeed_mph": ("overspeed_mps", mph_to_mps),
    "reaction_s": ("reaction_time_s", float),
    "runaway_mphps": ("runaway_accel_mps2", mphps_to_mps2),
    "runaway_s": ("runaway_time_s", float),
    "propulsion_removal_s": ("propulsion_removal_s", float),
    "dead_time_s": ("dead_time_s", float),
    "brake_build_up_s": ("build_up_s", float),
    "brake_build_up_fraction": ("build_up_fraction", float),
    "brake_rate_mphps": ("brake_rate_mps2", mphps_to_mps2),
    "overhang_ft": ("overhang_m", ft_to_m),
}


def _base_parameters(path: Path, parts: PartsConfig) -> Ieee1698Parameters:
    """The worst-case parameters: §3.2's defaults with the [parts] overrides, in SI."""
    given = parts.model_dump(exclude={"mas_mph"}, exclude_none=True)
    overrides = {_PART_FIELDS[k][0]: _PART_FIELDS[k][1](v) for k, v in given.items()}
    try:
        return Ieee1698Parameters(**overrides)
    except ValueError as exc:
        raise StudyError(str(path), "parts", str(exc)) from None


def _target(path: Path, safety: SafetyConfig) -> tuple[float, SafetyTarget | None]:
    """The target of eqs (7)-(8), given or derived from [safety.operations] (ch. 4)."""
    if safety.operations is None:
        if safety.target_probability is None:  # SafetyConfig already refuses this
            raise StudyError(str(path), "safety", "needs target_probability or operations")
        return safety.target_probability, None
    try:
        target = safety_target(Operations(**safety.operations.model_dump()))
    except ValueError as exc:
        raise StudyError(str(path), "safety.operations", str(exc)) from None
    if not MIN_TARGET <= target.target_probability < 1.0:
        raise StudyError(str(path), "safety.operations",
                         f"gives a target of {target.target_probability:.3g}, outside "
                         f"[{MIN_TARGET}, 1) that the exceedance rule resolves")
    return target.target_probability, target


#: [distributions] key -> (factor, conversion of its values to SI): the [parts] keys but two.
#: entry_speed_mph and runaway need the MAS and the worst-case runaway rate, see _factors.
_DISTRIBUTED: Final = {k: v for k, v in _PART_FIELDS.items()
                       if k not in ("overspeed_mph", "brake_build_up_fraction")}


#: Factors in the order of Table 2's and Table 5's columns (and of the parts, A to J): the
#: stated probabilities are multiplied in this order, as the paper does.
_PAPER_ORDER: Final = (
    "overspeed_mps", "reaction_time_s", "runaway_accel_mps2", "runaway_time_s",
    "propulsion_removal_s", "dead_time_s", "build_up_s", "brake_rate_mps2", "mu", "offset_m",
    "overhang_m",
)


def _factors(
    path: Path, config: SbdFile, base: Ieee1698Parameters, target: float
) -> list[tuple[str, Factor]]:
    """Each given distribution as a Factor, with its key path under [distributions]."""
    d, mas_mph = config.distributions, config.parts.mas_mph
    keyed: list[tuple[str, Factor]] = []
    if d.entry_speed_mph is not None:  # Figure 23: absolute speeds; factor A is relative
        keyed.append(_factor(path, "entry_speed_mph", "overspeed_mps",
                             [(mph_to_mps(v - mas_mph), p) for v, p in d.entry_speed_mph]))
    if d.runaway is not None:  # Figure 26: no runaway coasts through D and E
        keyed.append(_factor(path, "runaway", "runaway_accel_mps2",
                             [(base.runaway_accel_mps2 if on else 0.0, p) for on, p in d.runaway]))
    for key, (name, to_si) in _DISTRIBUTED.items():
        pairs = getattr(d, key)
        if pairs is not None:
            keyed.append(_factor(path, key, name, [(to_si(v), p) for v, p in pairs]))
    if d.braking is not None:
        keyed.extend(_braking_factors(path, d.braking, target))
    return sorted(keyed, key=lambda kf: _PAPER_ORDER.index(kf[1].name))


def _braking_factors(path: Path, b: BrakingConfig, target: float) -> list[tuple[str, Factor]]:
    """Factors mu and offset_m of adhesion braking, §6.7 (Table 4, Figures 43-44)."""
    if isinstance(b.mu, tuple):
        keyed = [_factor(path, "braking.mu", "mu", b.mu)]
    else:
        keyed = [("distributions.braking.mu", Factor.constant("mu", b.mu))]
    if b.offsets_ft is not None:
        keyed.append(_factor(path, "braking.offsets_ft", "offset_m",
                             [(ft_to_m(o), p) for o, p in b.offsets_ft], b.cumulative))
    elif b.gaussian_sigma_ft is not None and b.gaussian_step_ft is not None:
        keyed.append(("distributions.braking.gaussian_sigma_ft",
                      _gaussian_offsets(path, b.gaussian_sigma_ft, b.gaussian_step_ft, target)))
    return keyed


def _factor(path: Path, key: str, name: str, pairs: Sequence[tuple[float, float]],
            cumulative: bool = False) -> tuple[str, Factor]:
    """Factor.of under its key path; the library's ValueError names that key."""
    try:
        return f"distributions.{key}", Factor.of(name, pairs, cumulative)
    except ValueError as exc:
        problem = str(exc).removeprefix(f"{name}: ")
        raise StudyError(str(path), f"distributions.{key}", problem) from None


def _gaussian_offsets(path: Path, sigma_ft: float, step_ft: float, target: float) -> Factor:
    """Figure 43's N(0, sigma) offsets on a step grid, cut at a tail of target / 10."""
    try:
        offsets = OffsetDistribution.gaussian(
            ft_to_m(sigma_ft), ft_to_m(step_ft), target / GAUSSIAN_TAIL_DIVISOR)
    except ValueError:
        raise StudyError(str(path), "distributions.braking.gaussian_step_ft",
                         f"too small for gaussian_sigma_ft = {sigma_ft}: more than "
                         f"{MAX_GAUSSIAN_OFFSETS} offsets needed") from None
    return Factor.of("offset_m", zip(offsets.offsets_m, offsets.probabilities, strict=True))


def _adhesion(b: BrakingConfig | None) -> AdhesionBraking | None:
    return None if b is None else AdhesionBraking(mphps_to_mps2(b.build_up_rate_mphps), b.formula)
