"""Pass/fail map of one scheme's scan search: headway across, offset up (capacity.analysis.scan).

From the ``scan`` table (capacity.run.tables.scan_frame: one row per simulated headway and
offset) and the scheme's ``summary`` row: a filled marker where the run passed, a cross where
it failed, the refinement's runs smaller; the reported minimum headway (the stable region's
lower edge) as a dashed line with a star at its best offset, an isolated window's smallest
passing headway as a dotted line (docs/models/headway-search.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from capacity.analysis.blocking import require_columns
from capacity.output.charts import COLOURS, save_figure
from capacity.output.figures import new_figure

PASS_COLOUR: Final = COLOURS[2]
FAIL_COLOUR: Final = COLOURS[5]
SCAN_CHART_COLUMNS: Final = ("headway_s", "offset_frac", "passed", "stage")


def pass_fail_figure(scan: pd.DataFrame, summary_row: pd.Series, scheme: str) -> Figure:
    """The scan's verdicts of one scheme, the reported minimum marked."""
    require_columns(scan, SCAN_CHART_COLUMNS, "scan")
    if scan.empty:
        raise ValueError(f"{scheme}: no scan runs to draw")
    fig, ax = new_figure(figsize=(9.0, 4.5), layout="constrained")
    for stage, size in (("scan", 36.0), ("refine", 16.0)):
        rows = scan[scan["stage"] == stage]
        passed = rows["passed"].astype(bool)
        for verdict, marker, colour, where in (("passes", "o", PASS_COLOUR, passed),
                                               ("fails", "x", FAIL_COLOUR, ~passed)):
            if where.any():
                ax.scatter(rows.loc[where, "headway_s"], rows.loc[where, "offset_frac"],
                           s=size, marker=marker, color=colour, label=f"{verdict} ({stage})")
    _mark_minimum(ax, summary_row)
    ax.set_xlabel("scheduled headway (s)")
    ax.set_ylabel("offset of the second direction\n(fraction of the headway)")
    ax.set_ylim(-0.08, 1.0)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(f"Pass/fail by headway and offset: {scheme} "
                 "(a headway passes when any offset passes)", fontsize=10)
    return fig


def _mark_minimum(ax: Axes, row: pd.Series) -> None:
    min_s, offset = float(row["min_headway_s"]), float(row["best_offset_frac"])
    if math.isfinite(min_s):
        ax.axvline(min_s, color="black", ls="--", lw=1.0,
                   label=f"minimum headway {min_s:g} s")
        ax.scatter([min_s], [offset], s=140, marker="*", color="black",
                   zorder=5, label=f"best offset {offset:g} x headway")
    isolated_s = float(row["isolated_min_headway_s"])
    if math.isfinite(isolated_s):
        ax.axvline(isolated_s, color=PASS_COLOUR, ls=":", lw=1.2,
                   label=f"isolated window from {isolated_s:g} s")


def pass_fail_chart(scan: pd.DataFrame, summary_row: pd.Series, scheme: str,
                    path: Path) -> Path:
    return save_figure(pass_fail_figure(scan, summary_row, scheme), path)
