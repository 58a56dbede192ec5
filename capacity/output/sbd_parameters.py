"""The ``sbd_parameters`` table: every train's IEEE 1698 SBD parameters and their sources.

One row per train and parameter, in the mix's order and §3.2's order of the parameters
(capacity.braking.ieee1698.Ieee1698Parameters): the IEEE 1698 parts that read it (Thurston
2012 §3.2), its value in SI units and where it came from (capacity.study.sbd_sources).  The
console prints it grouped by source after the summary (:func:`sbd_parameters_text`).
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from capacity.braking.ieee1698 import PARTS
from capacity.study.sbd_sources import PARAMETERS, TrainSbd

COLUMNS = ("train", "parameter", "parts", "value", "source")


def sbd_parameters_frame(trains: Sequence[TrainSbd]) -> pd.DataFrame:
    """The table's rows, each train once (the first of a name in the mix)."""
    rows, seen = [], set()
    for t in trains:
        if t.train in seen:
            continue
        seen.add(t.train)
        for name in PARAMETERS:
            parts = ", ".join(p.letter for p in PARTS if name in p.reads)
            rows.append((t.train, name, parts, getattr(t.parameters, name), t.sources[name]))
    return pd.DataFrame(rows, columns=list(COLUMNS))


def sbd_parameters_text(frame: pd.DataFrame) -> str:
    """The table grouped by train and source: ``lrv  the train: ...  brake_rate_mps2 0.3934``."""
    lines = ["SBD parameters (IEEE 1698, Thurston 2012 §3.2), by train and source:"]
    for (train, source), group in frame.groupby(["train", "source"], sort=False):
        values = ", ".join(f"{p} {v:.4g}" for p, v in zip(group["parameter"], group["value"],
                                                           strict=True))
        lines.append(f"  {train}: {source}: {values}")
    return "\n".join(lines)
