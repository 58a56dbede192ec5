"""Tractive effort and running resistance: the acceleration a train has at a speed and grade.

    a(v, G) = min(a_max, (F(v) - R(v) - m g G / 100) / (k m))          (SI; G in %, + uphill)

- F(v) = min(F_start, P / v), the tractive effort at the rail: a starting effort F_start (the
  adhesion limit of a locomotive, "weight on drivers times the coefficient of friction", or an
  EMU's motor current limit) up to the base speed P / F_start, then the power P at the rail
  (Thurston 2012 Appendix B, "the vehicle's fixed power output").
- R(v) = A + B v + C v², the Davis running resistance.  The library builds it with the Modified
  Davis equation (Thurston 2012 §2.3 eq. 2 after Hay 1982; per vehicle TTCI PBEA 2012 F3.5.3):
  R = 0.6 W + 20 n + 0.01 W V + K V² lbf (W tons, n axles, V mph, K per vehicle).
- The grade force m g G / 100 (PBEA F3.5.2, 20 lb per ton and per cent, the 0.2195 mphps per
  per cent of Thurston 2012 Appendix B) with G the mean grade under the train (PBEA F3.4.1);
  curves count as 0.04 % of up-grade per degree of curvature (PBEA F3.5.2, 0.8 against 20 lb
  per ton; Thurston 2012 Appendix B: "1° of curvature is the equivalent of 0.04% grade").
- k, the rotating-mass factor: the train's inertia over its mass (1.0: none).
- a_max, the train's maximum acceleration, which its traction control never exceeds
  ("a maximum net acceleration can be imposed ... for passenger comfort", Thurston 2012
  Appendix B).  It is therefore an upper bound of a(v, G) everywhere: the SBD's runaway
  acceleration (IEEE 1698 parts D, E) and the interlocking's horizon may take it.

>>> davis = DavisResistance(a_n=2000.0, b_n_per_mps=40.0, c_n_per_mps_sq=6.0)
>>> davis.force_n(10.0)   # 2000 + 400 + 600
3000.0
>>> t = Traction(TractiveEffort(starting_n=100e3, power_w=1e6), davis, rotating_mass_factor=1.05)
>>> t.effort.base_speed_mps
10.0
>>> round(t.accel_mps2(mass_kg=100e3, speed_mps=10.0), 4)   # (100 kN - 3 kN) / 105 t
0.9238
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from capacity.core.units import G_MPS2, KG_PER_TON, MPS2_PER_MPHPS, MPS_PER_MPH, lbf_to_n

# Modified Davis equation, Thurston 2012 §2.3 eq. 2 and TTCI PBEA 2012 F3.5.3 (lbf, tons, mph)
DAVIS_A_LBF_PER_TON: Final = 0.6  # bearing resistance, 0.6 W
DAVIS_AXLE_LBF: Final = 20.0  # 20 n: per axle
DAVIS_B_LBF_PER_TON_MPH: Final = 0.01  # flange resistance, 0.01 W V
K_AERO_LOCO: Final = 0.294  # PBEA F3.5.3: K of a locomotive (lbf/mph² per locomotive)
K_AERO_CAR: Final = 0.07  # PBEA F3.5.3: K of a trailing car (lbf/mph² per car)
PERCENT: Final = 100.0  # a grade of G % rises G m per 100 m (PBEA F3.4.1)
# PBEA F3.5.2: F_CRV = -0.8 W Crv_AVG against F_GRD = -20 W %Grd_AVG (lbf, tons)
CURVE_GRADE_PCT_PER_DEG: Final = 0.8 / 20.0
# Thurston 2012 Appendix B: its TPC accelerates a ton by 1 mphps with 95.6 lb ("T = 95.6 W
# (V2 - V1) / Fa"), where the mass alone takes 2000 lb x 0.44704 / 9.80665 = 91.2 lb: the
# rest is the rotating masses, a factor of 1.049, which the library's passenger stock takes.
TPC_LBF_PER_TON_MPHPS: Final = 95.6
PASSENGER_ROTATING_MASS_FACTOR: Final = TPC_LBF_PER_TON_MPHPS * G_MPS2 / (2000.0 * MPS2_PER_MPHPS)
# PBEA F3.9 moves a freight train by m = W / g: no rotating mass.
FREIGHT_ROTATING_MASS_FACTOR: Final = 1.0


def _positive(name: str, value: float, *, zero: bool = False) -> None:
    if not (math.isfinite(value) and (value >= 0.0 if zero else value > 0.0)):
        raise ValueError(f"{name} must be {'>= 0' if zero else '> 0'} and finite, got {value}")


@dataclass(frozen=True, slots=True)
class DavisResistance:
    """R(v) = A + B v + C v², the running resistance on level tangent track (N, v in m/s)."""

    a_n: float
    b_n_per_mps: float  # N per m/s
    c_n_per_mps_sq: float  # N per (m/s)²

    def __post_init__(self) -> None:
        for name in ("a_n", "b_n_per_mps", "c_n_per_mps_sq"):
            _positive(name, getattr(self, name), zero=True)

    def force_n(self, speed_mps: float) -> float:
        """R(v) (N), always >= 0: it opposes motion."""
        v = abs(speed_mps)
        return self.a_n + self.b_n_per_mps * v + self.c_n_per_mps_sq * v * v


@dataclass(frozen=True, slots=True)
class DavisVehicle:
    """Vehicles alike in a train, for the Modified Davis equation (US units, as the spec)."""

    count: int
    weight_tons: float  # each, short tons
    axles: int  # each
    k_aero_lbf_per_mph_sq: float  # K of each vehicle (PBEA F3.5.3: 0.294 locomotive, 0.07 car)

    def __post_init__(self) -> None:
        if self.count < 1 or self.axles < 1:
            raise ValueError("a vehicle group needs at least one vehicle with one axle")
        _positive("weight_tons", self.weight_tons)
        _positive("k_aero_lbf_per_mph_sq", self.k_aero_lbf_per_mph_sq, zero=True)


def modified_davis(vehicles: Sequence[DavisVehicle]) -> DavisResistance:
    """The train's Davis coefficients in SI from the Modified Davis equation, summed over its
    vehicles: A = 0.6 W + 20 n, B = 0.01 W, C = sum K (lbf, lbf/mph, lbf/mph²; PBEA F3.5.3).

    >>> r = modified_davis([DavisVehicle(3, 208.0, 8, 0.294), DavisVehicle(100, 93.76, 4, 0.07)])
    >>> round(r.force_n(22.352) / 4.4482216152605)   # 50 mph: W 10000 tons, 424 axles (lbf)
    39185
    """
    w_tons = sum(v.count * v.weight_tons for v in vehicles)
    n_axles = sum(v.count * v.axles for v in vehicles)
    k_sum = sum(v.count * v.k_aero_lbf_per_mph_sq for v in vehicles)
    return DavisResistance(
        a_n=float(lbf_to_n(DAVIS_A_LBF_PER_TON * w_tons + DAVIS_AXLE_LBF * n_axles)),
        b_n_per_mps=float(lbf_to_n(DAVIS_B_LBF_PER_TON_MPH * w_tons)) / MPS_PER_MPH,
        c_n_per_mps_sq=float(lbf_to_n(k_sum)) / MPS_PER_MPH**2,
    )


@dataclass(frozen=True, slots=True)
class TractiveEffort:
    """F(v) = min(F_start, P / v): starting effort up to the base speed, then constant power."""

    starting_n: float
    power_w: float  # at the rail

    def __post_init__(self) -> None:
        _positive("starting_n", self.starting_n)
        _positive("power_w", self.power_w)

    @property
    def base_speed_mps(self) -> float:
        """Where the power limit takes over from the starting effort."""
        return self.power_w / self.starting_n

    def force_n(self, speed_mps: float) -> float:
        v = abs(speed_mps)
        return self.starting_n if v <= self.base_speed_mps else self.power_w / v


@dataclass(frozen=True, slots=True)
class Traction:
    """A train's tractive-effort curve, its running resistance and its rotating-mass factor."""

    effort: TractiveEffort
    resistance: DavisResistance
    rotating_mass_factor: float  # inertia / mass, >= 1

    def __post_init__(self) -> None:
        k = self.rotating_mass_factor
        if not (math.isfinite(k) and k >= 1.0):
            raise ValueError(f"rotating_mass_factor must be >= 1 and finite, got {k}")

    def accel_mps2(self, mass_kg: float, speed_mps: float, grade_pct: float = 0.0) -> float:
        """(F(v) - R(v) - m g G / 100) / (k m), uncapped; negative where the train cannot
        hold its speed (a steep up-grade, or above its balancing speed)."""
        _positive("mass_kg", mass_kg)
        grade_n = mass_kg * G_MPS2 * grade_pct / PERCENT
        net_n = self.effort.force_n(speed_mps) - self.resistance.force_n(speed_mps) - grade_n
        return net_n / (self.rotating_mass_factor * mass_kg)


def starting_effort_n(mass_kg: float, accel_mps2: float, rotating_mass_factor: float,
                      resistance: DavisResistance) -> float:
    """The starting tractive effort that gives ``accel_mps2`` from a standstill on level track:
    k m a + R(0) (a train whose maximum acceleration is given, not its effort)."""
    return rotating_mass_factor * mass_kg * accel_mps2 + resistance.force_n(0.0)


def effective_grade_pct(grade_pct: float, curvature_deg_per_100ft: float) -> float:
    """The mean grade under the train plus its curves as grade (PBEA F3.5.2, 0.04 % per
    degree of curvature per 100 ft).

    >>> round(effective_grade_pct(0.5, 2.0), 6)
    0.58
    """
    return grade_pct + CURVE_GRADE_PCT_PER_DEG * curvature_deg_per_100ft


def passenger_traction(n_cars: int, car_tons: float, axles_per_car: int, power_w: float,
                       start_accel_mps2: float) -> Traction:
    """Cars alike (short tons each): Modified Davis over them (Thurston 2012 §2.3 eq. 2; the
    lead car with PBEA F3.5.3's locomotive drag coefficient, the others with its car's), the
    TPC's rotating mass (Thurston 2012 Appendix B), and the starting effort that gives
    ``start_accel_mps2`` from a stand on level track, then ``power_w`` at the rail."""
    cars = [DavisVehicle(1, car_tons, axles_per_car, K_AERO_LOCO)]
    if n_cars > 1:
        cars.append(DavisVehicle(n_cars - 1, car_tons, axles_per_car, K_AERO_CAR))
    davis = modified_davis(cars)
    k = PASSENGER_ROTATING_MASS_FACTOR
    start_n = starting_effort_n(n_cars * car_tons * KG_PER_TON, start_accel_mps2, k, davis)
    return Traction(TractiveEffort(start_n, power_w), davis, k)


def freight_traction(n_locos: int, loco_tons: float, loco_axles: int, loco_start_n: float,
                     loco_power_w: float, n_cars: int, car_tons: float, car_axles: int
                     ) -> Traction:
    """Locomotives (each ``loco_start_n`` starting effort, ``loco_power_w`` at the rail)
    pulling cars: Modified Davis over both (PBEA F3.5.3), no rotating mass (PBEA F3.9)."""
    davis = modified_davis([DavisVehicle(n_locos, loco_tons, loco_axles, K_AERO_LOCO),
                            DavisVehicle(n_cars, car_tons, car_axles, K_AERO_CAR)])
    effort = TractiveEffort(n_locos * loco_start_n, n_locos * loco_power_w)
    return Traction(effort, davis, FREIGHT_ROTATING_MASS_FACTOR)
