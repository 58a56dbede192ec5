"""Rolling stock the on-board models and SUMO's vehicle types are built from.

The built-in LRV is the dissertation's light rail vehicle (001_0580496f3dee73eb.txt):
22,455 lb per axle (§6.6) and 2 mphps maximum acceleration (§3.2 part D), an 800 ft
train as Appendix C assumes.  Service braking defaults to the IEEE 1698 full braking rate
of §3.2 (0.88 mphps), so the driver never plans to brake harder than the SBD assumes.
"""

from __future__ import annotations

from dataclasses import dataclass

from capacity.units import ft_to_m, lb_to_kg, mphps_to_mps2

LRV_AXLE_LOAD_LB = 22_455.0  # 001 §6.6: "22,455 pounds per axle"
LRV_MAX_ACCEL_MPHPS = 2.0  # 001 §3.2 part D: 2.0 mphps
LRV_TRAIN_LENGTH_FT = 800.0  # 001 Appendix C: "the train length is assumed to be 800 feet"
LRV_AXLES_PER_CAR = 6  # an articulated six-axle LRV; only the mass depends on it
LRV_CAR_LENGTH_FT = 90.0
SERVICE_BRAKE_MPHPS = 0.88  # 001 §3.2 parts H+I
# Emergency braking with magnetic track brakes (an assumption: the dissertation gives none);
# above the 4.1 mphps that dry rail allows (001 §7.1), so adhesion, not the brakes, limits it.
EMERGENCY_BRAKE_MPHPS = 4.5


@dataclass(frozen=True, slots=True)
class RollingStock:
    """One train as the controller and SUMO see it (SI units)."""

    name: str
    length_m: float
    max_accel_mps2: float
    service_decel_mps2: float
    emergency_decel_mps2: float
    mass_kg: float

    def __post_init__(self) -> None:
        for field in ("length_m", "max_accel_mps2", "service_decel_mps2", "mass_kg"):
            if not getattr(self, field) > 0:
                raise ValueError(f"{field} must be > 0, got {getattr(self, field)}")
        if self.emergency_decel_mps2 < self.service_decel_mps2:
            raise ValueError("emergency_decel_mps2 must be >= service_decel_mps2")


def lrv(length_m: float | None = None, service_decel_mps2: float | None = None) -> RollingStock:
    """The dissertation's LRV train; mass from the axle load over the cars of the train."""
    train_length_m = ft_to_m(LRV_TRAIN_LENGTH_FT) if length_m is None else length_m
    n_cars = max(1, round(train_length_m / ft_to_m(LRV_CAR_LENGTH_FT)))
    service = (
        mphps_to_mps2(SERVICE_BRAKE_MPHPS) if service_decel_mps2 is None else service_decel_mps2
    )
    return RollingStock(
        name="lrv",
        length_m=train_length_m,
        max_accel_mps2=mphps_to_mps2(LRV_MAX_ACCEL_MPHPS),
        service_decel_mps2=service,
        emergency_decel_mps2=max(service, mphps_to_mps2(EMERGENCY_BRAKE_MPHPS)),
        mass_kg=lb_to_kg(LRV_AXLE_LOAD_LB) * LRV_AXLES_PER_CAR * n_cars,
    )


BUILT_IN_STOCK = {"lrv": lrv}
