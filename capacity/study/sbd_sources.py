"""Each train's IEEE 1698 SBD parameters, from the train itself, and where each came from.

A train's worst-case SBD (Thurston 2012 §3.2, parts A-J) takes what the train says of itself
first, then the study's overrides, then the train's own (each later one wins):

- **the train** (capacity.model.stock.RollingStock): parts H+I, the braking rate, are its
  guaranteed rate ``guaranteed_decel_mps2`` (the LRV's is §3.2's 0.88 mphps), or its emergency
  rate where it gives none; parts D and E, the runaway acceleration, are its maximum
  acceleration ``max_accel_mps2``;
- ``[sbd]``, the study's overrides, then the train's own ``sbd`` table;
- what none of them gives is §3.2's value, the dissertation's LRV's: the LRV's own for the
  LRV, *another train's* for every other one.

``TrainSbd.sources`` names the source of every parameter, so that the summary and the report
can list them and ``validate`` can warn when a train runs on the LRV's values
(:meth:`TrainSbd.borrowed`) or on its nominal emergency rate.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

from capacity.braking.ieee1698 import Ieee1698Parameters
from capacity.model.stock import RollingStock

__all__ = ["LRV_DEFAULT", "PARAMETERS", "STUDY", "TRAIN", "TrainSbd", "train_sbd"]

LRV_DEFAULT = "IEEE 1698 default: the LRV's (Thurston 2012 §3.2)"
OWN_DEFAULT = "the LRV's own (Thurston 2012 §3.2)"
GUARANTEED = "the train: guaranteed_decel_mps2"
EMERGENCY = "the train: emergency_decel_mps2 (no guaranteed_decel_mps2 given)"
ACCELERATION = "the train: max_accel_mps2"
STUDY = "study override: [sbd]"
TRAIN = "study override: the train's sbd"
PARAMETERS = tuple(f.name for f in fields(Ieee1698Parameters))


@dataclass(frozen=True, slots=True)
class TrainSbd:
    """One train's SBD parameters and, by parameter name, where each came from."""

    train: str
    parameters: Ieee1698Parameters
    sources: Mapping[str, str]

    @property
    def borrowed(self) -> tuple[str, ...]:
        """The parameters taken from the LRV's values for a train that is not the LRV."""
        return tuple(k for k in PARAMETERS if self.sources[k] == LRV_DEFAULT)

    @property
    def nominal_braking(self) -> bool:
        """Whether the braking rate is the train's nominal emergency rate (none guaranteed)."""
        return self.sources["brake_rate_mps2"] == EMERGENCY


def train_sbd(stock: RollingStock, study: Mapping[str, float] | None = None,
              train: Mapping[str, float] | None = None, library: str | None = None
              ) -> TrainSbd:
    """``stock``'s SBD parameters with the study's ``[sbd]`` and the train's own overrides;
    ``library``: the library entry it is (``[rolling_stock] name``; None: ``stock.name``)."""
    values: dict[str, float] = {}
    default = OWN_DEFAULT if (library or stock.name) == "lrv" else LRV_DEFAULT
    sources = dict.fromkeys(PARAMETERS, default)
    if stock.guaranteed_decel_mps2 is not None:
        values["brake_rate_mps2"], sources["brake_rate_mps2"] = (
            stock.guaranteed_decel_mps2, GUARANTEED)
    else:
        values["brake_rate_mps2"], sources["brake_rate_mps2"] = (
            stock.emergency_decel_mps2, EMERGENCY)
    values["runaway_accel_mps2"], sources["runaway_accel_mps2"] = (
        stock.max_accel_mps2, ACCELERATION)
    for overrides, source in ((study or {}, STUDY), (train or {}, TRAIN)):
        values.update(overrides)
        sources.update(dict.fromkeys(overrides, source))
    return TrainSbd(stock.name, Ieee1698Parameters(**values), sources)
