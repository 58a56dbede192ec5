"""Rolling stock the on-board models and SUMO's vehicle types are built from: the library.

``BUILT_IN_STOCK`` maps each ``[rolling_stock] name`` of a study to a factory that takes two
optional overrides, ``length_m`` and ``service_decel_mps2``:

- ``lrv``: the dissertation's light rail vehicle (Thurston 2012): 22,455 lb per
  axle (§6.6) and 2 mphps maximum acceleration (§3.2 part D), an 800 ft train as Appendix C
  assumes.  Its guaranteed braking rate is the IEEE 1698 full braking rate of §3.2 parts H+I
  (0.88 mphps), and service braking defaults to it, so the driver never plans to brake
  harder than the SBD assumes.  Traction: 2 mphps from a standstill, then 520 kW per car at
  the rail (``LRV_POWER_PER_CAR_W``, an assumption).
- ``emu``: a generic 4-car commuter EMU (an assumption of this tool, see ``EMU_*``).
- ``unit-freight``, ``unit-aluminum-coal``, ``manifest-freight``, ``intermodal-freight``: the
  four train types of the TTCI predictive braking enforcement algorithm
  (TTCI PBEA 2012, PBEA v3.3 F3.1.1), each as one representative consist.  Its
  braking comes from the nominal brake shoe force of Table F1 and the shoe friction of F3.5.4;
  the consist itself (cars, weights, lengths, locomotive power) is an assumption, see
  ``FreightConsist`` and ``FREIGHT_CONSISTS``.

Every library train has a tractive-effort curve and a Davis running resistance
(capacity.model.traction): passenger stock the Modified Davis equation over its cars
(Thurston 2012 §2.3 eq. 2), its lead car with a locomotive's drag coefficient (an
assumption), and the rotating-mass factor of Thurston 2012 Appendix B; freight its locomotives'
adhesion and power, PBEA F3.5.3's resistance and no rotating mass (PBEA F3.9, m = W / g).

>>> stock = BUILT_IN_STOCK["manifest-freight"]()
>>> round(stock.length_m), round(stock.mass_kg / 1000), round(stock.service_decel_mps2, 3)
(1325, 5839, 0.306)
>>> from capacity.core.units import mph_to_mps, mps2_to_mphps
>>> lrv_train = BUILT_IN_STOCK["lrv"]()
>>> round(mps2_to_mphps(lrv_train.accel_mps2(0.0)), 3), round(mps2_to_mphps(
...     lrv_train.accel_mps2(mph_to_mps(50.0))), 3)   # 2 mphps from a stand; at 50 mph
(2.0, 0.745)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final, Literal, Protocol

from capacity.core.reprs import repr_without
from capacity.core.units import (
    G_MPS2,
    KG_PER_TON,
    ft_to_m,
    hp_to_w,
    lb_to_kg,
    lbf_to_n,
    m_to_ft,
    mphps_to_mps2,
)
from capacity.model.etcs_brakes import OnboardBrakes
from capacity.model.traction import (
    K_AERO_CAR,
    K_AERO_LOCO,
    Traction,
    freight_traction,
    passenger_traction,
)

LRV_AXLE_LOAD_LB = 22_455.0  # Thurston 2012 §6.6: "22,455 pounds per axle"
LRV_MAX_ACCEL_MPHPS = 2.0  # Thurston 2012 §3.2 part D: 2.0 mphps
# Thurston 2012 Appendix C: "the train length is assumed to be 800 feet"
LRV_TRAIN_LENGTH_FT = 800.0
LRV_AXLES_PER_CAR = 6  # an articulated six-axle LRV; only the mass depends on it
LRV_CAR_LENGTH_FT = 90.0
# Power at the rail per car: an assumption, the 4 x 130 kW motor rating of a six-axle Siemens
# S700 LRV (Railvolution 2020) taken as the power at the rail.  With 2 mphps from a stand the
# base speed is 20 mph; at 50 mph the LRV accelerates at 0.745 mphps.
LRV_POWER_PER_CAR_W: Final = 4 * 130e3
SERVICE_BRAKE_MPHPS = 0.88  # Thurston 2012 §3.2 parts H+I
# Emergency braking with magnetic track brakes (an assumption: the dissertation gives none);
# above the 4.1 mphps that dry rail allows (Thurston 2012 §7.1), so adhesion, not the brakes,
# limits it.
EMERGENCY_BRAKE_MPHPS = 4.5

# A generic 4-car commuter EMU.  An assumption of this tool, not from the specs: round figures
# typical of current suburban EMUs (about 24 m and 45 t a car, 1.0 m/s^2 starting acceleration).
EMU_CARS: Final = 4
EMU_LENGTH_M: Final = 97.0
EMU_MASS_KG: Final = 180_000.0
EMU_MAX_ACCEL_MPS2: Final = 1.0
EMU_SERVICE_DECEL_MPS2: Final = 0.9
EMU_EMERGENCY_DECEL_MPS2: Final = 1.3
# Its guaranteed rate for the SBD (IEEE 1698 parts H+I): the service rate, well below the
# nominal emergency rate, as a rate that must hold on poor adhesion (an assumption too).
EMU_GUARANTEED_DECEL_MPS2: Final = 0.9
# Its power at the rail, 2 MW (11 kW/t; an assumption too): the base speed is 38 km/h, and
# at 100 km/h it accelerates at about 0.3 m/s².
EMU_POWER_W: Final = 2.0e6
EMU_AXLES_PER_CAR: Final = 4

# TTCI PBEA 2012; US units, as the spec writes them.
BCP_CONTROL_PSI: Final = 64.0  # F3.1.1: nominal brake shoe force is given at 64 psi BCP
COF_SHOE_WHEEL_MIN: Final = 0.255  # F3.5.4: 0.255 + 0.11 e^(-0.07 v), its limit at high speed
LOCO_NET_BRAKE_RATIO: Final = 0.28  # F3.1.1: 28 % net brake ratio at 64 psi BCP
N_SHORT_CARS: Final = 10  # F3.1.1: locomotive brakes applied below N_SHORT (8-15 "reasonable")
# F3.3.2.7, Boyle's law over emergency reservoir : auxiliary reservoir : brake cylinder volumes
# 3.5 : 2.5 : 1.  From a fully charged brake (ARP = ARP_NOM, BCP = 0) an emergency application
# equalises at (2.5 + 3.5) / 7 of ARP_NOM.
EMERGENCY_EQUALISATION: Final = 6.0 / 7.0
HP_LBF_MPH: Final = 375.0  # 1 hp = 550 ft lbf/s = 375 lbf mph (definition of the horsepower)
LB_PER_TON: Final = 2000.0  # the spec's "tons" are US short tons (capacity.core.units.KG_PER_TON)

# Assumptions of this tool (not in the spec), the same for every freight consist:
BRAKE_PIPE_PSI: Final = 90.0  # brake pipe charged to 90 psi (the brake-ratio test of F1.5.1)
LOCO_WEIGHT_TONS: Final = 208.0  # a six-axle AC road locomotive, 416,000 lb
LOCO_LENGTH_FT: Final = 74.0
LOCO_AXLES: Final = 6
LOCO_RAIL_HP: Final = 3600.0  # 4400 hp diesel, about 82 % of it at the rail
LOCO_ADHESION: Final = 0.35  # tractive effort at most 35 % of the locomotive weight (AC traction)

FreightType = Literal["unit", "unit-aluminum-coal", "manifest", "intermodal"]


@dataclass(frozen=True, slots=True)
class RollingStock:
    """One train as the controller and SUMO see it (SI units)."""

    name: str
    length_m: float
    max_accel_mps2: float
    service_decel_mps2: float
    emergency_decel_mps2: float
    mass_kg: float
    freight: FreightConsist | None = None  # the PBEA F3.1.1 consist of a freight train
    etcs: OnboardBrakes | None = None  # supervision = "etcs": its ETCS brake data (Friman)
    # the rate its brakes guarantee in any condition the SBD covers (IEEE 1698 parts H+I);
    # None: not known, the SBD then takes the emergency rate (capacity.study.sbd_sources)
    guaranteed_decel_mps2: float | None = None
    # its tractive-effort curve and running resistance (None: it accelerates at
    # max_accel_mps2 at every speed and grade, an assumption the study warns of)
    traction: Traction | None = None

    def __post_init__(self) -> None:
        for field in ("length_m", "max_accel_mps2", "service_decel_mps2", "mass_kg"):
            value = getattr(self, field)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{field} must be > 0 and finite, got {value}")
        if not self.emergency_decel_mps2 >= self.service_decel_mps2:
            raise ValueError(
                f"emergency_decel_mps2 ({self.emergency_decel_mps2:g}) must be >= "
                f"service_decel_mps2 ({self.service_decel_mps2:g})")
        g = self.guaranteed_decel_mps2
        if g is not None and not 0.0 < g <= self.emergency_decel_mps2:
            raise ValueError(f"guaranteed_decel_mps2 ({g:g}) must be > 0 and at most "
                             f"emergency_decel_mps2 ({self.emergency_decel_mps2:g})")

    def __repr__(self) -> str:
        """The dataclass repr, without ``traction`` while it is None (run keys hash it)."""
        return repr_without(self, {"traction"} if self.traction is None else set())

    def accel_mps2(self, speed_mps: float, grade_pct: float = 0.0) -> float:
        """The most it can accelerate at ``speed_mps`` on ``grade_pct`` (the mean grade under
        it, curves included: capacity.model.traction.effective_grade_pct): its traction's
        acceleration, never above max_accel_mps2; max_accel_mps2 itself without traction."""
        if self.traction is None:
            return self.max_accel_mps2
        return min(self.max_accel_mps2,
                   self.traction.accel_mps2(self.mass_kg, speed_mps, grade_pct))


class StockFactory(Protocol):
    """A library entry: the train, optionally of another length or service braking rate."""

    def __call__(self, length_m: float | None = None,
                 service_decel_mps2: float | None = None) -> RollingStock: ...


def lrv(length_m: float | None = None, service_decel_mps2: float | None = None) -> RollingStock:
    """The dissertation's LRV train; mass from the axle load over the cars of the train."""
    train_length_m = ft_to_m(LRV_TRAIN_LENGTH_FT) if length_m is None else length_m
    n_cars = max(1, round(train_length_m / ft_to_m(LRV_CAR_LENGTH_FT)))
    service = (
        mphps_to_mps2(SERVICE_BRAKE_MPHPS) if service_decel_mps2 is None else service_decel_mps2
    )
    car_lb = LRV_AXLE_LOAD_LB * LRV_AXLES_PER_CAR
    accel_mps2 = mphps_to_mps2(LRV_MAX_ACCEL_MPHPS)
    return RollingStock(
        name="lrv",
        length_m=train_length_m,
        max_accel_mps2=accel_mps2,
        service_decel_mps2=service,
        emergency_decel_mps2=max(service, mphps_to_mps2(EMERGENCY_BRAKE_MPHPS)),
        mass_kg=lb_to_kg(car_lb) * n_cars,
        guaranteed_decel_mps2=mphps_to_mps2(SERVICE_BRAKE_MPHPS),
        traction=passenger_traction(n_cars, car_lb / LB_PER_TON, LRV_AXLES_PER_CAR,
                                    LRV_POWER_PER_CAR_W * n_cars, accel_mps2),
    )


def emu(length_m: float | None = None, service_decel_mps2: float | None = None) -> RollingStock:
    """The generic 4-car EMU; another length changes the number of cars, and so the mass."""
    train_length_m = EMU_LENGTH_M if length_m is None else length_m
    n_cars = max(1, round(train_length_m / (EMU_LENGTH_M / EMU_CARS)))
    service = EMU_SERVICE_DECEL_MPS2 if service_decel_mps2 is None else service_decel_mps2
    car_kg = EMU_MASS_KG / EMU_CARS
    return RollingStock(
        name="emu",
        length_m=train_length_m,
        max_accel_mps2=EMU_MAX_ACCEL_MPS2,
        service_decel_mps2=service,
        emergency_decel_mps2=max(service, EMU_EMERGENCY_DECEL_MPS2),
        mass_kg=car_kg * n_cars,
        guaranteed_decel_mps2=EMU_GUARANTEED_DECEL_MPS2,
        traction=passenger_traction(n_cars, car_kg / KG_PER_TON, EMU_AXLES_PER_CAR,
                                    EMU_POWER_W / EMU_CARS * n_cars, EMU_MAX_ACCEL_MPS2),
    )


@dataclass(frozen=True, slots=True)
class FreightConsist:
    """The consist data of PBEA F3.1.1 for one representative train (US units, as the spec).

    All cars are alike; ``loaded_fraction`` of them are loaded (N_LOADED / N_CARS).  The
    locomotives are grouped at the head end and their brakes are not bail-limited.
    """

    train_type: FreightType
    n_locos: int
    n_cars: int
    loaded_fraction: float
    loaded_car_tons: float
    empty_car_tons: float
    car_length_ft: float
    axles_per_car: int = 4

    def __post_init__(self) -> None:
        if self.n_locos < 1 or self.n_cars < 1 or self.axles_per_car < 1:
            raise ValueError("a consist needs at least one locomotive, one car and one axle")
        if not 0.0 <= self.loaded_fraction <= 1.0:
            raise ValueError(f"loaded_fraction must lie in [0, 1], got {self.loaded_fraction}")
        if not 0.0 < self.empty_car_tons <= self.loaded_car_tons or self.car_length_ft <= 0:
            raise ValueError("car weights must satisfy 0 < empty <= loaded; length > 0")

    @property
    def trailing_tons(self) -> float:
        """W_CARS, the trailing weight (F3.1.1), in short tons."""
        f = self.loaded_fraction
        return self.n_cars * (f * self.loaded_car_tons + (1.0 - f) * self.empty_car_tons)

    @property
    def train_tons(self) -> float:
        return self.trailing_tons + self.n_locos * LOCO_WEIGHT_TONS

    @property
    def length_ft(self) -> float:
        """L_TRAIN, including the locomotives."""
        return self.n_locos * LOCO_LENGTH_FT + self.n_cars * self.car_length_ft


def nominal_brake_shoe_force_lbf(consist: FreightConsist) -> float:
    """F_B,NOM = F_B,NOM,CARS + F_B,NOM,LOCS of PBEA F3.1.1, Table F1 (lbf, all brakes operable)."""
    w_cars_lb = consist.trailing_tons * LB_PER_TON
    n_axles = consist.n_cars * consist.axles_per_car
    loaded_per_axle, empty_per_axle = {
        "unit": (0.093 * w_cars_lb / n_axles, 4962.0),
        "unit-aluminum-coal": (0.11 * w_cars_lb / n_axles, 3975.0),
        "manifest": (5870.0, 5044.0),
        "intermodal": (6895.0, 3746.0),
    }[consist.train_type]
    f = consist.loaded_fraction
    cars_lbf = n_axles * (loaded_per_axle * f + empty_per_axle * (1.0 - f))
    locos_lbf = (consist.n_locos * LOCO_NET_BRAKE_RATIO * LOCO_WEIGHT_TONS * LB_PER_TON
                 if consist.n_cars < N_SHORT_CARS else 0.0)
    return cars_lbf + locos_lbf


def brake_rigging_efficiency(bcp_psi: float) -> float:
    """Eff, the relative efficiency of the brake rigging at a BCP (PBEA F3.3.5)."""
    return 0.0 if bcp_psi < 8.0 else 1.14 - 8.97 / bcp_psi


def brake_decel_mps2(consist: FreightConsist, bcp_psi: float) -> float:
    """Deceleration from the air brakes alone at a BCP: F3.3.5 shoe force times F3.5.4 friction.

    F_B,SHOE = F_B,NOM * BCP / 64 * Eff and F_BRK = F_B,SHOE * COF, with the lowest COF at any
    speed, so that the constant rate never overstates it; train resistance is left out.
    """
    shoe_lbf = (nominal_brake_shoe_force_lbf(consist) * bcp_psi / BCP_CONTROL_PSI
                * brake_rigging_efficiency(bcp_psi))
    return shoe_lbf * COF_SHOE_WHEEL_MIN / (consist.train_tons * LB_PER_TON) * G_MPS2


def resistance_lbf(consist: FreightConsist, v_mph: float) -> float:
    """R_TRAIN of PBEA F3.5.3 (Modified Davis equation), lbf, at v_mph."""
    w_tons = consist.train_tons
    n_total = consist.n_cars * consist.axles_per_car + consist.n_locos * LOCO_AXLES
    aero = K_AERO_LOCO * consist.n_locos + K_AERO_CAR * consist.n_cars
    return 0.6 * w_tons + 20.0 * n_total + 0.01 * w_tons * v_mph + aero * v_mph**2


def consist_traction(consist: FreightConsist) -> Traction:
    """The consist's locomotives pulling it (capacity.ptc.traction's effort: 35 % adhesion,
    then the rail horsepower) against PBEA F3.5.3's resistance, the cars' weights averaged
    (the equation is linear in them)."""
    return freight_traction(
        consist.n_locos, LOCO_WEIGHT_TONS, LOCO_AXLES,
        float(lbf_to_n(LOCO_ADHESION * LOCO_WEIGHT_TONS * LB_PER_TON)),
        float(hp_to_w(LOCO_RAIL_HP)),
        consist.n_cars, consist.trailing_tons / consist.n_cars, consist.axles_per_car)


def freight_stock(name: str, consist: FreightConsist) -> RollingStock:
    """A consist as rolling stock: full service at 64 psi BCP, emergency at equalisation."""
    emergency_bcp_psi = EMERGENCY_EQUALISATION * BRAKE_PIPE_PSI
    mass_kg = consist.train_tons * KG_PER_TON
    traction = consist_traction(consist)
    return RollingStock(
        name=name,
        length_m=ft_to_m(consist.length_ft),
        # its starting acceleration on level track, the most it ever accelerates
        max_accel_mps2=traction.accel_mps2(mass_kg, 0.0),
        service_decel_mps2=brake_decel_mps2(consist, BCP_CONTROL_PSI),
        emergency_decel_mps2=brake_decel_mps2(consist, emergency_bcp_psi),
        mass_kg=mass_kg,
        freight=consist,
        traction=traction,
    )


# Representative consists (assumptions of this tool; F3.1.1 lists the data, not the values):
# 286,000 lb (143 t) cars loaded; coal gondolas of 53 ft; manifest a mix of 60 ft cars, 70 %
# loaded at 110 t on average; intermodal 68 ft platforms of 70 t loaded.
FREIGHT_CONSISTS: Final = MappingProxyType({
    "unit-freight": FreightConsist("unit", 3, 100, 1.0, 143.0, 26.0, 53.0),
    "unit-aluminum-coal": FreightConsist("unit-aluminum-coal", 3, 110, 1.0, 143.0, 21.5, 53.0),
    "manifest-freight": FreightConsist("manifest", 2, 70, 0.7, 110.0, 30.0, 60.0),
    "intermodal-freight": FreightConsist("intermodal", 2, 80, 1.0, 70.0, 25.0, 68.0),
})


def _freight_factory(name: str) -> StockFactory:
    consist = FREIGHT_CONSISTS[name]

    def factory(length_m: float | None = None,
                service_decel_mps2: float | None = None) -> RollingStock:
        """The representative consist; another length changes its number of cars."""
        built = consist
        if length_m is not None:
            cars_ft = m_to_ft(length_m) - consist.n_locos * LOCO_LENGTH_FT
            built = dataclasses.replace(
                consist, n_cars=max(1, round(cars_ft / consist.car_length_ft)))
        stock = freight_stock(name, built)
        if length_m is not None:
            stock = dataclasses.replace(stock, length_m=length_m)
        if service_decel_mps2 is not None:
            stock = dataclasses.replace(
                stock, service_decel_mps2=service_decel_mps2,
                emergency_decel_mps2=max(service_decel_mps2, stock.emergency_decel_mps2))
        return stock

    return factory


BUILT_IN_STOCK: Final[Mapping[str, StockFactory]] = MappingProxyType({
    "lrv": lrv,
    "emu": emu,
    **{name: _freight_factory(name) for name in FREIGHT_CONSISTS},
})
