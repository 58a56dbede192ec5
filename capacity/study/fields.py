"""The building blocks of the study file's tables: a strict, frozen model and SI field types.

A table refuses unknown keys and is frozen once validated.  A field's type says its SI unit
and its range; it takes a plain SI number or a string with its unit, "50 mph", "3530 ft"
(:mod:`capacity.core.quantities`).  Shared by capacity.study.schema and the tables it is made of
(capacity.study.stock, capacity.study.adhesion).
"""

from __future__ import annotations

from typing import Annotated, Final

from pydantic import BaseModel, ConfigDict, Field

from capacity.core.quantities import (
    Kilograms,
    Metres,
    MetresPerSecond,
    MetresPerSecondSquared,
    Newtons,
    Seconds,
    Watts,
)

POSITIVE: Final = Field(gt=0, allow_inf_nan=False)
NON_NEGATIVE: Final = Field(ge=0, allow_inf_nan=False)
PositiveMetres = Annotated[Metres, POSITIVE]
NonNegativeMetres = Annotated[Metres, NON_NEGATIVE]
PositiveSeconds = Annotated[Seconds, POSITIVE]
NonNegativeSeconds = Annotated[Seconds, NON_NEGATIVE]
PositiveSpeed = Annotated[MetresPerSecond, POSITIVE]
NonNegativeSpeed = Annotated[MetresPerSecond, NON_NEGATIVE]
PositiveAcceleration = Annotated[MetresPerSecondSquared, POSITIVE]
NonNegativeAcceleration = Annotated[MetresPerSecondSquared, NON_NEGATIVE]
PositiveMass = Annotated[Kilograms, POSITIVE]
PositiveForce = Annotated[Newtons, POSITIVE]
NonNegativeForce = Annotated[Newtons, NON_NEGATIVE]
PositivePower = Annotated[Watts, POSITIVE]
NonNegativeFloat = Annotated[float, NON_NEGATIVE]
#: A name the outputs use in file and folder names (a study's name, a scheme's label): letters,
#: digits, "_", "-" and "." not first, at most 64 -- no separator, no "..", never absolute, so
#: nothing it names can leave the output folder.
FileStem = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")]
#: A chart's file name in the output folder: a FileStem ending in a format matplotlib writes.
ChartFile = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,59}\.(png|svg|pdf)$")]
#: The largest seed: SUMO's ``--seed`` is a C int.
MAX_SEED: Final = 2**31 - 1


class StrictModel(BaseModel):
    """A table of the study file: unknown keys are an error, and it is frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)
