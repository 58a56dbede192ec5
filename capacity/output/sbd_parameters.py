"""The ``sbd_parameters`` table: every train's SBD parameters and their sources.

One row per train, SBD and parameter, in the mix's order: first each train's IEEE 1698
worst-case SBD (Thurston 2012 §3.2; capacity.study.sbd_sources), then each statistical or
adhesion SBD the study's schemes run (Thurston 2012 ch. 5-7; capacity.study.statistical_sources):
its worst-case values, then its distributions (``value`` empty, ``distribution`` the values in
SI with their probabilities as the CONFIG states them), then its adhesion braking.  Each row
names the IEEE 1698 parts that read the parameter and where its value came from.  The console
prints it grouped by source after the summary (:func:`sbd_parameters_text`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final

import pandas as pd

from capacity.braking.ieee1698 import PARTS
from capacity.braking.sbd_table import MU_GRID
from capacity.braking.statistical import Factor
from capacity.study.sbd_sources import PARAMETERS, TrainSbd
from capacity.study.statistical_sources import MAPPED_MU, StatisticalSbd

COLUMNS = ("train", "sbd", "parameter", "parts", "value", "distribution", "source")
WORST_CASE: Final = "IEEE 1698 worst case"
#: The adhesion scheme's mu: a table for each value of the grid, the one mapped ahead used.
MAPPED: Final = f"{MU_GRID[0]:g} to {MU_GRID[-1]:g}, the value mapped ahead"
#: The parts the adhesion braking's own parameters feed (§6.7, ch. 7).
_ADHESION_PARTS: Final = {"mu": "H+I", "offset_m": "H+I", "build_up_rate_mps2": "G",
                          "max_decel_mps2": "H+I"}


def sbd_parameters_frame(trains: Sequence[TrainSbd],
                         statistical: Sequence[StatisticalSbd] = ()) -> pd.DataFrame:
    """The table's rows, each train once (the first of a name in the mix)."""
    rows: list[tuple[Any, ...]] = []
    for t in _first_of_each(trains):
        rows += [(t.train, WORST_CASE, name, _parts(name), getattr(t.parameters, name), "",
                  t.sources[name]) for name in PARAMETERS]
    for s in statistical:
        rows += _statistical_rows(s)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _first_of_each(trains: Sequence[TrainSbd]) -> list[TrainSbd]:
    first: dict[str, TrainSbd] = {}
    for t in trains:
        first.setdefault(t.train, t)
    return list(first.values())


def _parts(name: str) -> str:
    return _ADHESION_PARTS.get(name) or ", ".join(p.letter for p in PARTS if name in p.reads)


def _statistical_rows(s: StatisticalSbd) -> list[tuple[Any, ...]]:
    """Worst-case values, distributions, adhesion braking."""
    m = s.model
    rows: list[tuple[Any, ...]] = [(s.train, s.sbd, name, _parts(name), getattr(m.base, name),
                                    "", source) for name, source in s.sources.items()]
    rows += [(s.train, s.sbd, f.name, _parts(f.name), math.nan,
              MAPPED if s.factor_sources[f.name] == MAPPED_MU else _distribution(f),
              s.factor_sources[f.name]) for f in m.factors]
    if m.adhesion is not None:
        rows += [(s.train, s.sbd, name, _parts(name), getattr(m.adhesion, name), "", source)
                 for name, source in s.adhesion_sources.items()]
    return rows


def _distribution(f: Factor) -> str:
    """``value (probability), ...`` in SI, the probabilities as stated."""
    return ", ".join(f"{v:.4g} ({p:.3g})" for v, p in zip(f.values, f.weights, strict=True))


def sbd_parameters_text(frame: pd.DataFrame) -> str:
    """The table grouped by train, SBD and source: ``lrv: the train: ...: brake_rate_mps2
    0.3934`` for the worst case, ``lrv in thurston_table2 (...): ...`` for the others."""
    lines = ["SBD parameters (IEEE 1698, Thurston 2012 §3.2; statistical, ch. 5-7), by train "
             "and source:"]
    frame = frame.assign(sbd=frame.get("sbd", WORST_CASE), distribution=_texts(frame))
    for (train, sbd, source), group in frame.groupby(["train", "sbd", "source"], sort=False):
        values = ", ".join(f"{p} [{d}]" if d else f"{p} {v:.4g}" for p, v, d in zip(
            group["parameter"], group["value"], group["distribution"], strict=True))
        where = train if sbd == WORST_CASE else f"{train} in {sbd}"
        lines.append(f"  {where}: {source}: {values}")
    return "\n".join(lines)


def _texts(frame: pd.DataFrame) -> list[str]:
    """The distribution column as text ("" for none; a table read back has NaN there)."""
    if "distribution" not in frame:
        return [""] * len(frame)
    return ["" if isinstance(d, float) else str(d) for d in frame["distribution"]]
