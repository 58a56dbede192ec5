"""Headway chart: TPH per scheme, and run time against scheduled headway (the knee).

The right panel is the dissertation's Figure 14 view (001_0580496f3dee73eb.txt): the
longest run time of any train against the scheduled headway; below the minimum headway
trains queue and run times climb.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes

from capacity.sweep import SchemeResult

COLOURS = ("#1f4e79", "#c55a11", "#548235", "#7030a0", "#bf9000")


def headway_chart(results: Sequence[SchemeResult], tolerance: float, path: Path,
                  title: str) -> Path:
    fig, (ax_tph, ax_run) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    _tph_bars(ax_tph, results)
    _run_time_curves(ax_run, results, tolerance)
    fig.suptitle(title)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def _wrapped(label: str) -> str:
    """A scheme label broken at its hyphens into lines of about 14 characters."""
    return "\n".join(textwrap.wrap(label.replace("-", "- "), 14)).replace("- ", "-")


def _tph_bars(ax: Axes, results: Sequence[SchemeResult]) -> None:
    labels = [r.plan.label for r in results]
    x = range(len(results))
    bars = ax.bar(x, [r.tph for r in results], color=COLOURS[: len(results)], width=0.6,
                  label="simulated (with stations)")
    ax.scatter(x, [r.tph_analytic for r in results], marker="D", color="black", zorder=3,
               label="Appendix C, plain line at MAS")
    for bar, r in zip(bars, results, strict=True):
        ax.annotate(f"{r.tph:.1f} TPH\n{r.min_headway_s:.0f} s", (bar.get_x() + 0.3,
                    bar.get_height()), ha="center", va="bottom", fontsize=9,
                    xytext=(0, 3), textcoords="offset points")
    ax.set_xticks(list(x), [_wrapped(label) for label in labels], fontsize=8)
    ax.set_ylabel("trains per hour per direction (TPH)")
    ax.set_title("Capacity per signalling scheme")
    ax.set_ylim(0, 1.25 * max(max(r.tph, r.tph_analytic) for r in results))
    ax.legend(loc="upper left", fontsize=9)
    ax.grid(axis="y", alpha=0.3)


def _run_time_curves(ax: Axes, results: Sequence[SchemeResult], tolerance: float) -> None:
    for k, (colour, r) in enumerate(zip(COLOURS, results, strict=False)):
        headways = [p.headway_s for p in r.probes]
        ax.plot(headways, [p.max_run_time_s / 60.0 for p in r.probes], "o-", color=colour,
                ms=4, label=r.plan.label)
        limit_min = max(r.unimpeded_s.values()) * (1.0 + tolerance) / 60.0
        ax.axhline(limit_min, color=colour, ls=":", lw=1)
        ax.axvline(r.min_headway_s, color=colour, ls="--", lw=1)
        ax.annotate(f"knee {r.min_headway_s:.0f} s", (r.min_headway_s, limit_min),
                    xytext=(4, 8 + 14 * k), textcoords="offset points", color=colour,
                    fontsize=9)
    ax.set_xlabel("scheduled headway (s)")
    ax.set_ylabel("longest train run time (min)")
    ax.set_title(f"Run time vs headway (dotted: unimpeded + {tolerance:.0%})")
    ax.legend(fontsize=9)
    ax.grid(alpha=0.3)
