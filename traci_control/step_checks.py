"""The safety invariants the controller checks after every simulated step.

A train's front must never pass the movement authority it was granted; its speed must never
exceed the speed it was permitted plus the tolerance, unless it is braking as hard as the rail
(or its brakes) allow (``over_curve_at_brake_limit``): two curves may ask for more than the
train has -- the last step of a stop (about 0.5 m/s², more than wet rail or a freight train
gives), and, where the rail limits the brakes, a lower adhesion estimate stepping the curve
down.  Then the train does all it can, and being past its MA is what stays fatal.  Any other
speed above the curve -- an on-board model braking harder than the train can -- is a
violation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from capacity.core.errors import SafetyViolation
from traci_control.live_train import ControlledTrain

__all__ = ["MA_TOLERANCE_M", "StepLimits", "over_curve_at_brake_limit"]

MA_TOLERANCE_M: Final = 1e-6
_DECEL_TOLERANCE_MPS2: Final = 1e-3


@dataclass(frozen=True, slots=True)
class StepLimits:
    """What one train type is checked against: the speed tolerance, whether the rail may limit
    its brakes (the supervision's ``rail_limited``), its brakes' rate and the step."""

    speed_tolerance_mps: float
    rail_limited: bool
    brakes_mps2: float
    dt_s: float


def over_curve_at_brake_limit(train: ControlledTrain, front_m: float, speed_mps: float,
                              time_s: float, limits: StepLimits) -> bool:
    """SafetyViolation if the step just simulated broke an invariant (module docstring); True
    if the train is over its curve but braking at its limit (counted, not fatal)."""
    if front_m > train.ma_m + MA_TOLERANCE_M:
        raise SafetyViolation(f"t={time_s:.1f} s: {train.vehicle_id} front {front_m:.2f} m "
                              f"is beyond its movement authority {train.ma_m:.2f} m")
    if speed_mps <= train.permitted_mps + limits.speed_tolerance_mps:
        return False
    if _braking_at_limit(train, speed_mps, limits):
        return True
    raise SafetyViolation(f"t={time_s:.1f} s: {train.vehicle_id} at {speed_mps:.3f} m/s "
                          f"exceeds its permitted speed {train.permitted_mps:.3f} m/s")


def _braking_at_limit(train: ControlledTrain, speed_mps: float, limits: StepLimits) -> bool:
    """Over its curve, but braking as hard as the rail (or the brakes) allow."""
    if not limits.rail_limited and train.permitted_mps > 0.0:
        return False
    cap = min(train.decel_cap_mps2, limits.brakes_mps2)
    achieved_mps2 = (train.speed_mps - speed_mps) / limits.dt_s
    return achieved_mps2 >= cap - _DECEL_TOLERANCE_MPS2
