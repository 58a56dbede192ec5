"""A train's ``etcs`` table in a study file: the on-board brake data of ``supervision = "etcs"``.

Friman (002_4b3ce75bcadfd6d5.txt) §2.3, §2.4, §4: a deceleration table and a brake delay for
the emergency brake (EBI) and the service brake (SBI, W, P), the W and P time margins, and the
release speed the on-board gives a station stop (capacity.etcs.onboard).  Speeds in km/h as the
paper writes them, like the calculator's CASE file (README "ETCS braking-curve calculator").
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from capacity.etcs.inputs import BrakeModel, DecelSegment, OnboardBrakes
from capacity.study_fields import NonNegativeSeconds, StrictModel
from capacity.units import kmh_to_mps


class DecelConfig(StrictModel):
    """One deceleration segment: speeds above the previous ``to_kmh`` up to this one."""

    to_kmh: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    mps2: Annotated[float, Field(ge=0, allow_inf_nan=False)]


class BrakeConfig(StrictModel):
    delay_s: NonNegativeSeconds
    decel: Annotated[tuple[DecelConfig, ...], Field(min_length=1)]

    def model(self) -> BrakeModel:
        return BrakeModel(self.delay_s, tuple(DecelSegment(kmh_to_mps(d.to_kmh), d.mps2)
                                              for d in self.decel))


class EtcsConfig(StrictModel):
    emergency: BrakeConfig
    service: BrakeConfig
    w_s: NonNegativeSeconds = 3.0
    p_s: NonNegativeSeconds = 2.0
    station_release_kmh: Annotated[float, Field(ge=0, le=600)] = 30.0

    def brakes(self) -> OnboardBrakes:
        """The on-board brake data (ValueError for a table beyond the paper's limits)."""
        return OnboardBrakes(self.emergency.model(), self.service.model(), self.w_s, self.p_s,
                             kmh_to_mps(self.station_release_kmh))
