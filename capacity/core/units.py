"""Unit conversion at the package boundary; everything inside is SI (m, s, kg, N, Pa).

The dissertation (Thurston, §3.2 and Appendix C) and the TTCI/AAR braking material work in US
customary units: mph, ft, mphps (mph per second), lb, short tons, psi, lbf.  Convert once, here,
and keep SI everywhere else (STYLE.md §2).  Every factor is exact by definition unless noted.

All functions are plain multiplications, so they accept a ``float`` or a numpy array and return
the same kind:

>>> round(mph_to_mps(50.0), 5)
22.352
>>> round(m_to_ft(mph_to_mps(1.0)), 6)   # 1 mph = 5280/3600 ft/s, the "1.4666" of eq (3)
1.466667
>>> mph_to_mps(np.array([0.0, 10.0])).tolist()
[0.0, 4.4704]
"""

from __future__ import annotations

from typing import Final, TypeVar

import numpy as np
import numpy.typing as npt

#: A float or a float64 array; conversions return the same kind they are given.
FloatOrArray = TypeVar("FloatOrArray", float, npt.NDArray[np.float64])

M_PER_FT: Final = 0.3048  # international foot, exact (1959 international yard and pound agreement)
MPS_PER_MPH: Final = 0.44704  # 1 mph = 1609.344 m / 3600 s, exact
MPS_PER_KMH: Final = 1.0 / 3.6  # 1 km/h = 1000 m / 3600 s, exact
MPS2_PER_MPHPS: Final = 0.44704  # 1 mph/s (the spec's "mphps") = 0.44704 m/s^2, exact
KG_PER_LB: Final = 0.45359237  # avoirdupois pound, exact (1959 agreement)
KG_PER_TON: Final = 907.18474  # US short ton = 2000 lb, exact
PA_PER_PSI: Final = 6894.757293168  # lbf/in^2 = N_PER_LBF / 0.0254^2 (NIST SP 811, App. B.8)
N_PER_LBF: Final = 4.4482216152605  # pound-force = KG_PER_LB * G_MPS2, exact
G_MPS2: Final = 9.80665  # standard gravity, exact (3rd CGPM, 1901)
# mechanical horsepower, 550 ft lbf/s = 550 * M_PER_FT * N_PER_LBF W, exact (NIST SP 811, App. B.8)
W_PER_HP: Final = 745.69987158227022


def mph_to_mps(speed_mph: FloatOrArray) -> FloatOrArray:
    """Miles per hour to metres per second."""
    return speed_mph * MPS_PER_MPH


def mps_to_mph(speed_mps: FloatOrArray) -> FloatOrArray:
    """Metres per second to miles per hour."""
    return speed_mps / MPS_PER_MPH


def kmh_to_mps(speed_kmh: FloatOrArray) -> FloatOrArray:
    """Kilometres per hour to metres per second.

    >>> kmh_to_mps(36.0)
    10.0
    """
    return speed_kmh / 3.6


def mps_to_kmh(speed_mps: FloatOrArray) -> FloatOrArray:
    """Metres per second to kilometres per hour."""
    return speed_mps * 3.6


def ft_to_m(length_ft: FloatOrArray) -> FloatOrArray:
    """Feet to metres."""
    return length_ft * M_PER_FT


def m_to_ft(length_m: FloatOrArray) -> FloatOrArray:
    """Metres to feet."""
    return length_m / M_PER_FT


def mphps_to_mps2(accel_mphps: FloatOrArray) -> FloatOrArray:
    """Miles per hour per second (the spec's "mphps") to m/s^2."""
    return accel_mphps * MPS2_PER_MPHPS


def mps2_to_mphps(accel_mps2: FloatOrArray) -> FloatOrArray:
    """m/s^2 to miles per hour per second."""
    return accel_mps2 / MPS2_PER_MPHPS


def lb_to_kg(mass_lb: FloatOrArray) -> FloatOrArray:
    """Pounds (mass) to kilograms."""
    return mass_lb * KG_PER_LB


def kg_to_lb(mass_kg: FloatOrArray) -> FloatOrArray:
    """Kilograms to pounds (mass)."""
    return mass_kg / KG_PER_LB


def tons_to_kg(mass_tons: FloatOrArray) -> FloatOrArray:
    """US short tons (2000 lb) to kilograms."""
    return mass_tons * KG_PER_TON


def kg_to_tons(mass_kg: FloatOrArray) -> FloatOrArray:
    """Kilograms to US short tons (2000 lb)."""
    return mass_kg / KG_PER_TON


def psi_to_pa(pressure_psi: FloatOrArray) -> FloatOrArray:
    """Pounds-force per square inch to pascals."""
    return pressure_psi * PA_PER_PSI


def pa_to_psi(pressure_pa: FloatOrArray) -> FloatOrArray:
    """Pascals to pounds-force per square inch."""
    return pressure_pa / PA_PER_PSI


def lbf_to_n(force_lbf: FloatOrArray) -> FloatOrArray:
    """Pounds-force to newtons."""
    return force_lbf * N_PER_LBF


def n_to_lbf(force_n: FloatOrArray) -> FloatOrArray:
    """Newtons to pounds-force."""
    return force_n / N_PER_LBF


def hp_to_w(power_hp: FloatOrArray) -> FloatOrArray:
    """Mechanical horsepower to watts.

    >>> round(hp_to_w(1.0) / (550.0 * M_PER_FT * N_PER_LBF), 12)
    1.0
    """
    return power_hp * W_PER_HP
