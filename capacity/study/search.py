"""The ``[sweep]`` keys of the headway search: ``search`` and the scan's grid and offsets.

``search = "bisection"`` (the default) is the coarse grid and bisection of
capacity.analysis.headway; ``search = "scan"`` simulates every headway of a grid at every
offset of ``offsets`` (capacity.analysis.scan, docs/models/headway-search.md).  The grid is
``scan_headways_s``, or ``scan_from_s`` to ``scan_to_s`` every ``scan_step_s``; the offsets are
fractions of the headway in [0, 1), by default :data:`DEFAULT_OFFSETS`.

Each key is checked by its own validator (``validate_default``), so a mistake is one error
naming that key (``sweep.scan_step_s: ...``), not the table.
"""

from __future__ import annotations

import math
from typing import Annotated, Final, Literal

from pydantic import AfterValidator, Field, ValidationInfo

from capacity.study.fields import PositiveSeconds

SearchName = Literal["bisection", "scan"]
#: The offsets a scan tries when the study names none: a quarter of the headway apart.
DEFAULT_OFFSETS: Final = (0.0, 0.25, 0.5, 0.75)
RANGE_KEYS: Final = ("scan_from_s", "scan_to_s", "scan_step_s")
_GRID_DIGITS: Final = 6  # a range's headways rounded to the microsecond: 0.1 + 0.2 is 0.3


def _scan(info: ValidationInfo) -> bool:
    return info.data.get("search") == "scan"


def _only_for_scan(value: object, info: ValidationInfo) -> None:
    if value is not None and not _scan(info):
        raise ValueError('only with search = "scan"')


def _scan_headways(value: tuple[float, ...] | None, info: ValidationInfo
                   ) -> tuple[float, ...] | None:
    _only_for_scan(value, info)
    if value is not None and len(value) < 2:
        raise ValueError("needs at least two headways")
    if value is not None and list(value) != sorted(set(value)):
        raise ValueError("must be strictly increasing")
    return value


def _range_key(value: float | None, info: ValidationInfo) -> float | None:
    """One of scan_from_s, scan_to_s, scan_step_s: for a scan without scan_headways_s, all
    three; with it, none."""
    _only_for_scan(value, info)
    if not _scan(info) or "scan_headways_s" not in info.data:
        return value
    listed = info.data["scan_headways_s"] is not None
    if listed and value is not None:
        raise ValueError("give scan_headways_s or scan_from_s, scan_to_s and scan_step_s, "
                         "not both")
    if not listed and value is None:
        raise ValueError('search = "scan" needs scan_headways_s, or scan_from_s, scan_to_s '
                         "and scan_step_s")
    if info.field_name == "scan_to_s" and value is not None:
        from_s = info.data.get("scan_from_s")
        if from_s is not None and value <= from_s:
            raise ValueError(f"must be above scan_from_s ({from_s:g} s)")
    if info.field_name == "scan_step_s" and value is not None:
        _check_step(value, info.data.get("scan_from_s"), info.data.get("scan_to_s"))
    return value


def _check_step(step_s: float, from_s: float | None, to_s: float | None) -> None:
    if from_s is not None and to_s is not None and step_s > to_s - from_s:
        raise ValueError(f"{step_s:g} s leaves one headway between scan_from_s ({from_s:g} s) "
                         f"and scan_to_s ({to_s:g} s); a scan needs at least two")


def _offsets(value: tuple[float, ...], info: ValidationInfo) -> tuple[float, ...]:
    if not value:
        raise ValueError("needs at least one offset (0.0: the directions depart together)")
    if len(set(value)) != len(value):
        raise ValueError("must be distinct")
    if value != DEFAULT_OFFSETS:
        _only_for_scan(value, info)
    return tuple(sorted(value))


Fraction = Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
ScanHeadways = Annotated[tuple[PositiveSeconds, ...] | None, Field(validate_default=True),
                         AfterValidator(_scan_headways)]
ScanRangeKey = Annotated[PositiveSeconds | None, Field(validate_default=True),
                         AfterValidator(_range_key)]
Offsets = Annotated[tuple[Fraction, ...], AfterValidator(_offsets)]


def scan_grid_s(listed_s: tuple[float, ...] | None, from_s: float | None, to_s: float | None,
                step_s: float | None) -> tuple[float, ...]:
    """The scan's headways: the list, or ``from_s`` every ``step_s`` up to ``to_s`` (included
    when the step lands on it).

    >>> scan_grid_s(None, 60.0, 120.0, 30.0)
    (60.0, 90.0, 120.0)
    >>> scan_grid_s(None, 60.0, 100.0, 30.0)
    (60.0, 90.0)
    """
    if listed_s is not None:
        return listed_s
    if from_s is None or to_s is None or step_s is None:
        raise ValueError("a scan needs scan_headways_s, or scan_from_s, scan_to_s and "
                         "scan_step_s")
    n = math.floor((to_s - from_s) / step_s + 1e-9)
    return tuple(round(from_s + k * step_s, _GRID_DIGITS) for k in range(n + 1))
