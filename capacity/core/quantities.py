"""Values written with their unit ("50 mph", "3530 ft") read into the SI unit of a field's name.

A study key carries its SI unit in its name (STYLE.md §2): ``_m``, ``_s``, ``_mps``, ``_mps2``,
``_kg``, ``_pct``.  A plain number is already in that unit and is left exactly as it is, for
pydantic to check as before.  A string "NUMBER UNIT" is converted once, here, with the factors
of :mod:`capacity.core.units`.  A unit of another dimension ("50 ft" for a speed) or an unknown one
is a ``ValueError`` that says what was given and which units the key accepts.

Accepted spellings (case does not matter; spaces around "/" and between number and unit are
optional):

============  ============  ==========================================================
dimension     SI (suffix)   spellings
============  ============  ==========================================================
length        m (_m)        m, km, ft, mi, mile, miles
time          s (_s)        s, min, h
speed         m/s (_mps)    m/s, mps, km/h, kmh, kph, mph
acceleration  m/s² (_mps2)  m/s^2, m/s², m/s2, m/s/s, mps2, km/h/s, mphps, mph/s
mass          kg (_kg)      kg, t, tonne, tonnes, lb, lbs, short ton, short tons
force         N (_n)        n, kn, lbf
power         W (_w)        w, kw, mw, hp
grade         % (_pct)      a plain number only
============  ============  ==========================================================

"t" and "tonne" are the metric tonne (1000 kg); "short ton" is the US ton of 2000 lb that the
TTCI material calls "tons".  A bare "ton" is refused because it is ambiguous.

>>> parse_quantity("50 mph", SPEED)
22.352
>>> parse_quantity("3530 ft", LENGTH)
1075.944
>>> parse_quantity("520 kW", POWER)
520000.0
>>> to_si(22.352, SPEED)   # a plain number is SI already
22.352
>>> parse_quantity("50 ft", SPEED)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: '50 ft' is a length, not a speed; write a speed in m/s, mps, km/h, ... mph (or ...)
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from types import MappingProxyType
from typing import Annotated, Final

from pydantic import BeforeValidator

from capacity.core.units import (
    ft_to_m,
    hp_to_w,
    kmh_to_mps,
    lb_to_kg,
    lbf_to_n,
    mph_to_mps,
    mphps_to_mps2,
    tons_to_kg,
)

#: SI prefix kilo (SI Brochure, 9th ed., Table 7).
M_PER_KM: Final = 1000.0
#: The statute mile is 5280 ft (1959 international yard and pound agreement); with ft_to_m,
#: 1 mi = 1609.344 m exactly.
FT_PER_MI: Final = 5280.0
#: Minute and hour, non-SI units accepted for use with the SI (SI Brochure, Table 8).
S_PER_MIN: Final = 60.0
S_PER_H: Final = 3600.0
#: The tonne, 1000 kg (SI Brochure, Table 8).
KG_PER_TONNE: Final = 1000.0
#: SI prefixes kilo and mega (SI Brochure, 9th ed., Table 7), for forces and powers.
PER_KILO: Final = 1e3
PER_MEGA: Final = 1e6

Conversion = Callable[[float], float]


@dataclass(frozen=True, slots=True)
class Dimension:
    """A physical dimension: its name, its SI unit and how each accepted spelling converts."""

    name: str
    si_unit: str
    units: Mapping[str, Conversion]

    def accepted(self) -> str:
        return ", ".join(self.units)

    @property
    def a_name(self) -> str:
        """The name with its article: "a speed", "an acceleration"."""
        return f"{'an' if self.name[0] in 'aeiou' else 'a'} {self.name}"


def _times(factor: float) -> Conversion:
    def convert(value: float) -> float:
        return value * factor

    return convert


def _identity(value: float) -> float:
    return value


def _mi_to_m(length_mi: float) -> float:
    return ft_to_m(length_mi * FT_PER_MI)


LENGTH: Final = Dimension("length", "m", MappingProxyType({
    "m": _identity, "km": _times(M_PER_KM), "ft": ft_to_m,
    "mi": _mi_to_m, "mile": _mi_to_m, "miles": _mi_to_m,
}))
TIME: Final = Dimension("time", "s", MappingProxyType({
    "s": _identity, "min": _times(S_PER_MIN), "h": _times(S_PER_H),
}))
SPEED: Final = Dimension("speed", "m/s", MappingProxyType({
    "m/s": _identity, "mps": _identity, "km/h": kmh_to_mps, "kmh": kmh_to_mps,
    "kph": kmh_to_mps, "mph": mph_to_mps,
}))
ACCELERATION: Final = Dimension("acceleration", "m/s^2", MappingProxyType({
    "m/s^2": _identity, "m/s²": _identity, "m/s2": _identity, "m/s/s": _identity,
    # km/h per second: the speed conversion, per second
    "mps2": _identity, "km/h/s": kmh_to_mps, "mphps": mphps_to_mps2,
    "mph/s": mphps_to_mps2,
}))
MASS: Final = Dimension("mass", "kg", MappingProxyType({
    "kg": _identity, "t": _times(KG_PER_TONNE), "tonne": _times(KG_PER_TONNE),
    "tonnes": _times(KG_PER_TONNE), "lb": lb_to_kg, "lbs": lb_to_kg,
    "short ton": tons_to_kg, "short tons": tons_to_kg,
}))
FORCE: Final = Dimension("force", "N", MappingProxyType({
    "n": _identity, "kn": _times(PER_KILO), "lbf": lbf_to_n,
}))
POWER: Final = Dimension("power", "W", MappingProxyType({
    "w": _identity, "kw": _times(PER_KILO), "mw": _times(PER_MEGA), "hp": hp_to_w,
}))
DIMENSIONS: Final = (LENGTH, TIME, SPEED, ACCELERATION, MASS, FORCE, POWER)

#: Spellings refused with a hint rather than as unknown.
AMBIGUOUS: Final = MappingProxyType({
    "ton": "'t' (metric tonne, 1000 kg) or 'short ton' (2000 lb)",
    "tons": "'t' (metric tonne, 1000 kg) or 'short tons' (2000 lb)",
})

_QUANTITY: Final = re.compile(r"\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*")


def _spelling(unit: str) -> str:
    """Lower case, single spaces, no spaces around '/'."""
    return re.sub(r"\s*/\s*", "/", " ".join(unit.split())).lower()


def _dimension_of(unit: str) -> Dimension | None:
    return next((d for d in DIMENSIONS if unit in d.units), None)


def _takes(dimension: Dimension) -> str:
    return f"{dimension.accepted()} (or a plain number in {dimension.si_unit})"


def parse_quantity(text: str, dimension: Dimension) -> float:
    """``text`` ("NUMBER UNIT") in the SI unit of ``dimension``; ValueError if it is not one."""
    match = _QUANTITY.fullmatch(text)
    if match is None:
        raise ValueError(f"cannot read {text!r} as {dimension.a_name}: expected a number, or "
                         f"a number and a unit: {_takes(dimension)}")
    number, unit = float(match.group(1)), _spelling(match.group(2))
    if not unit:
        return number
    convert = dimension.units.get(unit)
    if convert is not None:
        return float(convert(number))
    if unit in AMBIGUOUS:
        raise ValueError(f"{text!r}: {unit!r} is ambiguous; write {AMBIGUOUS[unit]}")
    other = _dimension_of(unit)
    if other is not None:
        raise ValueError(f"{text!r} is {other.a_name}, not {dimension.a_name}; write "
                         f"{dimension.a_name} in {_takes(dimension)}")
    raise ValueError(f"unknown unit {match.group(2)!r} in {text!r}; {dimension.a_name} takes "
                     f"{_takes(dimension)}")


def _is_plain_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def to_si(value: object, dimension: Dimension) -> object:
    """A pydantic before-validator: a string with a unit becomes SI; anything else is untouched.

    Plain numbers, and strings pydantic itself reads as numbers ("22.352", "inf"), pass as they
    are, so that they are checked exactly as before units were accepted.
    """
    if isinstance(value, str) and not _is_plain_number(value):
        return parse_quantity(value, dimension)
    return value


def plain_number_only(value: object) -> object:
    """A pydantic before-validator for per-cent grades: no units, a plain number only."""
    if isinstance(value, str) and not _is_plain_number(value):
        raise ValueError(f"a grade is a plain number in per cent (e.g. 1.5), not {value!r}")
    return value


Metres = Annotated[float, BeforeValidator(partial(to_si, dimension=LENGTH))]
Seconds = Annotated[float, BeforeValidator(partial(to_si, dimension=TIME))]
MetresPerSecond = Annotated[float, BeforeValidator(partial(to_si, dimension=SPEED))]
MetresPerSecondSquared = Annotated[float, BeforeValidator(partial(to_si, dimension=ACCELERATION))]
Kilograms = Annotated[float, BeforeValidator(partial(to_si, dimension=MASS))]
Newtons = Annotated[float, BeforeValidator(partial(to_si, dimension=FORCE))]
Watts = Annotated[float, BeforeValidator(partial(to_si, dimension=POWER))]
Percent = Annotated[float, BeforeValidator(plain_number_only)]
