"""A finished study's charts, UIC 406 occupancy and HTML report (``capacity run`` writes them).

The charts use the tables of capacity.run.results (a scan search adds its pass/fail map per
scheme, capacity.output.pass_fail_chart); the Marey and speed-distance charts and the
occupancy use the *report runs* (one per scheme of the first sweep point, at its minimum
headway, with trajectories).  The track (signals, stations) comes from the built SUMO network
through the track database, as the simulation saw it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from capacity.analysis.blocking import (
    approach_blocks_of,
    blocking_stairs,
    moving_block_stairs,
    occupancy,
    trains_in_window,
)
from capacity.analysis.scan import RULE as SCAN_RULE
from capacity.braking.ieee1698 import SbdCurve
from capacity.model.schemes import Separation
from capacity.model.track import TrackDatabase
from capacity.output import charts, track_charts
from capacity.output.approach_chart import approach_chart
from capacity.output.html_report import ReportData, chart_from_file, runtime_versions, write_report
from capacity.output.pass_fail_chart import pass_fail_chart
from capacity.run.engine import StudyResult
from capacity.run.plans import open_rail_mu, sbd_of, stock_of
from capacity.run.spec import MAX_SPEED_FACTOR, SchemePlan
from capacity.study.axes import SweepPoint
from capacity.study.schema import Study

OCCUPANCY_WINDOW_S: Final = 3600.0  # UIC 406: the hour of the timetable that is compressed
MOVING_BLOCK_SEGMENT_M: Final = 50.0


@dataclass(frozen=True, slots=True)
class ReportScheme:
    plan: SchemePlan
    tracks: dict[str, TrackDatabase]
    trajectories: pd.DataFrame
    supervision: pd.DataFrame = field(default_factory=pd.DataFrame)  # ETCS trains' speeds
    approaches: pd.DataFrame = field(default_factory=pd.DataFrame)


def report_schemes(result: StudyResult) -> dict[str, list[ReportScheme]]:
    """Every point's schemes with the track their runs simulated and report-run trajectories,
    by point label: used by the occupancy and the charts."""
    return {p.label: _schemes(p, result) for p in result.points}


def _schemes(point: SweepPoint, result: StudyResult) -> list[ReportScheme]:
    plans = [r.plan for p, r in result.results if p is point]
    out = []
    for plan in plans:
        tracks = _simulated_tracks(result, point, plan)
        key = result.report_runs.get((point.label, plan.label))
        if key in result.records:
            rec = result.records[key]
            out.append(ReportScheme(plan, tracks, rec.trajectory_frame(),
                                    rec.supervision_frame(), rec.approach_frame()))
        else:
            out.append(ReportScheme(plan, tracks, pd.DataFrame()))
    return out


def _simulated_tracks(result: StudyResult, point: SweepPoint, plan: SchemePlan
                      ) -> dict[str, TrackDatabase]:
    """The track the scheme's runs at this point simulated (every run of a scheme and point
    is on the same network; a lone run may have one direction only); empty if none finished."""
    keys = [r.key for r in result.runs if r.point == point.label and r.scheme == plan.label]
    tracks: dict[str, TrackDatabase] = {}
    for k in keys:
        if k in result.records:
            tracks |= result.records[k].tracks
    return tracks


def _blocks(scheme: ReportScheme) -> dict[str, tuple[float, ...]] | None:
    if scheme.plan.kind.moving_block:
        return None
    return {d: (*t.signal_positions_m, t.length_m) for d, t in scheme.tracks.items()}


def stations_frame(tracks: dict[str, TrackDatabase]) -> pd.DataFrame:
    rows = [(d, i, s.name, s.stop_pos_m) for d, t in tracks.items()
            for i, s in enumerate(t.stations)]
    return pd.DataFrame(rows, columns=list(charts.STATION_COLUMNS))


def sbd_curves(study: Study, plans: Sequence[SchemePlan]) -> pd.DataFrame:
    """Distance each scheme keeps against speed (the SBD; fixed block: service braking)."""
    top_mps = study.network.mas_mps * MAX_SPEED_FACTOR
    speeds = np.linspace(0.0, top_mps, 60)
    frames = []
    for plan in plans:
        label = "SBD"
        if plan.sbd_table is not None:
            v, d = np.array(plan.sbd_table.speeds_mps), np.array(plan.sbd_table.distances_m)
        elif plan.adhesion_tables is not None:
            mu = open_rail_mu(study, plan)
            table = plan.adhesion_tables.for_mu(mu)
            v, d = np.array(table.speeds_mps), np.array(table.distances_m)
            label = f"SBD at adhesion {mu:.3f}"
        elif plan.kind.separation is Separation.WORST_CASE_SBD:
            curve = SbdCurve.from_parameters(sbd_of(study), top_mps)
            v, d = curve.speeds_mps, curve.distances_m + plan.margin_m
        else:
            v, d = speeds, speeds**2 / (2.0 * stock_of(study).service_decel_mps2)
            label = "service braking distance"
        frames.append(pd.DataFrame({"scheme": plan.label, "speed_mps": v, "sbd_m": d,
                                    "label": label}))
    return pd.concat(frames, ignore_index=True)


def occupancy_pct(study: Study, scheme: ReportScheme, direction: str,
                  curve: pd.DataFrame | None = None) -> float:
    """UIC 406 occupancy of the critical line section, one direction, first hour, in %.

    The line is cut into sections between consecutive stations (UIC 406 compresses a line
    section, not a whole line, whose span would include a train's whole run); each section's
    blocking-time stairs of the trains that enter it in the hour are compressed, and the
    highest occupancy is reported.
    """
    traj = scheme.trajectories
    if traj.empty:
        return math.nan
    traj = traj[traj["direction"] == direction]
    blocks = _blocks(scheme)
    if blocks is None:
        reach = None
        if curve is not None:
            speeds, distances = curve["speed_mps"].to_numpy(), curve["sbd_m"].to_numpy()

            def reach(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
                reached: npt.NDArray[np.float64] = np.interp(v, speeds, distances)
                return reached
        stairs = moving_block_stairs(traj, MOVING_BLOCK_SEGMENT_M,
                                     stock_of(study).service_decel_mps2, reach)
    else:
        stairs = blocking_stairs(traj, blocks, approach_blocks_of(scheme.plan.aspects))
    stops = [s.stop_pos_m for s in scheme.tracks[direction].stations]
    start_s = float(traj["time_s"].min())
    return max(
        (occupancy(trains_in_window(section, start_s, start_s + OCCUPANCY_WINDOW_S),
                   OCCUPANCY_WINDOW_S)
         for a, b in itertools.pairwise(stops)
         if not (section := stairs[(stairs["from_m"] >= a) & (stairs["from_m"] < b)]).empty),
        default=math.nan,  # one station: no section between stations to measure
    )


def with_occupancy(study: Study, result: StudyResult, summary: pd.DataFrame,
                   by_point: dict[str, list[ReportScheme]]) -> pd.DataFrame:
    """The summary with ``occupancy_pct``: UIC 406, first direction, every sweep point."""
    direction = study.timetable.directions[0]
    values: dict[tuple[str, str], float] = {}
    for point in result.points:
        schemes = by_point[point.label]
        curves = sbd_curves(point.study, [s.plan for s in schemes])
        for s in schemes:
            curve = curves[curves["scheme"] == s.plan.label]
            values[(point.label, s.plan.label)] = occupancy_pct(point.study, s, direction, curve)
    summary = summary.copy()
    summary["occupancy_pct"] = [values.get((p, s), math.nan)
                                for p, s in zip(summary["point"], summary["scheme"], strict=True)]
    return summary


def _finite(column: pd.Series) -> pd.Series:
    """Where a column holds a finite number; a column of runs that all failed or timed nothing
    holds only None (object dtype, which np.isfinite refuses)."""
    return pd.Series(np.isfinite(pd.to_numeric(column, errors="coerce").astype(float)),
                     index=column.index)


def write_charts(study: Study, result: StudyResult, frames: dict[str, pd.DataFrame],
                 folder: Path, by_point: dict[str, list[ReportScheme]]
                 ) -> list[tuple[str, Path, str]]:
    """Every chart of the study; (title, file, caption) in report order."""
    folder.mkdir(parents=True, exist_ok=True)
    point = result.points[0]
    schemes = by_point[point.label]
    scans = _pass_fail_charts(frames, point.label, folder)
    # schemes whose runs all failed (or never timed a run) have no headway to draw
    summary = frames["summary"][_finite(frames["summary"]["min_headway_s"])]
    sweep = frames["sweep"][_finite(frames["sweep"]["max_run_time_s"])]
    if summary.empty or sweep.empty:
        return scans + _track_charts(study, schemes, folder)
    curves = sbd_curves(point.study, [s.plan for s in schemes])
    first_summary = summary[summary["point"] == point.label]
    if first_summary.empty:
        first_summary = summary
    written = [
        ("Minimum headway per scheme", charts.min_headway_chart(
            first_summary, str(first_summary["scheme"].iloc[0]), folder / "min_headway.png"),
         f"gain in capacity over {first_summary['scheme'].iloc[0]}"),
        ("Run time against scheduled headway", charts.run_time_chart(
            sweep, summary, folder / "run_time.png", tolerance=study.sweep.tolerance),
         "the knee is the minimum headway (Thurston Figure 14)"),
        ("TPH against line speed", charts.tph_vs_speed_chart(
            summary, stock_of(study).length_m, curves, folder / "tph_vs_speed.png",
            mas_mps=study.network.mas_mps),
         "simulated points and the Appendix C curves (Figure 4 generalised)"),
        ("SBD against speed", charts.sbd_vs_speed_chart(curves, folder / "sbd_vs_speed.png"),
         "the distance each scheme's on-board model keeps"),
    ]
    written += scans + _track_charts(study, schemes, folder)
    return written


def _pass_fail_charts(frames: dict[str, pd.DataFrame], point: str, folder: Path
                      ) -> list[tuple[str, Path, str]]:
    """A scan search's pass/fail map of each scheme at the first sweep point (none for the
    bisection, which has no ``scan`` table)."""
    if "scan" not in frames:
        return []
    scan, summary = frames["scan"], frames["summary"]
    out = []
    for _, row in summary[summary["point"] == point].iterrows():
        rows = scan[(scan["point"] == point) & (scan["scheme"] == row["scheme"])]
        if rows.empty:
            continue
        path = pass_fail_chart(rows, row, str(row["scheme"]),
                               folder / f"pass_fail_{row['scheme']}.png")
        out.append((f"Pass/fail by headway and offset: {row['scheme']}", path,
                    f"{SCAN_RULE}; {row['pass_fail_pattern']}"))
    return out


def _track_charts(study: Study, schemes: list[ReportScheme],
                  folder: Path) -> list[tuple[str, Path, str]]:
    direction = study.timetable.directions[0]
    decel = stock_of(study).service_decel_mps2
    out = []
    for s in schemes:
        if s.trajectories.empty:
            continue
        traj = s.trajectories
        start_s = float(traj["time_s"].min())
        end_s = min(start_s + OCCUPANCY_WINDOW_S, float(traj["time_s"].max()))
        stations = stations_frame(s.tracks)
        out.append((f"Time-distance: {s.plan.label}", track_charts.marey_chart(
            traj, _blocks(s), stations, start_s, end_s, direction,
            folder / f"marey_{s.plan.label}.png", service_decel_mps2=decel,
            approach_blocks=approach_blocks_of(s.plan.aspects)),
            f"{direction}, first hour of the run at the minimum headway"))
        trains = sorted(traj.loc[traj["direction"] == direction, "train"].unique())
        train = trains[len(trains) // 2]
        out.append((f"Speed-distance: {s.plan.label}, {train}", track_charts.speed_distance_chart(
            traj, train, folder / f"speed_{s.plan.label}.png", stations=stations),
            "speed and the permitted (supervision) speed"))
        etcs = approach_chart(s.supervision, s.approaches, direction,
                              folder / f"etcs_approach_{s.plan.label}.png")
        if etcs is not None:
            out.append((f"ETCS approach: {s.plan.label}", etcs,
                        "speed with P, W, SBI and EBI approaching the end of authority"))
    return out


def write_html(path: Path, study_file: Path, study: Study, summary: pd.DataFrame,
               chart_files: list[tuple[str, Path, str]], tables: dict[str, pd.DataFrame],
               seeds: tuple[int, ...], wall_s: float) -> Path:
    """The self-contained report.html."""
    data = ReportData(
        title=f"{study.name}: capacity study",
        study_toml=study_file.read_text(encoding="utf-8"),
        summary=summary,
        charts=tuple(chart_from_file(p, title, caption) for title, p, caption in chart_files),
        versions=runtime_versions(),
        seeds=seeds,
        wall_s=wall_s,
        created=datetime.now(UTC).isoformat(timespec="seconds"),
        tables=tables,
    )
    return write_report(path, data)
