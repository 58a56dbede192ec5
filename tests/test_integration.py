"""Integration tests: the controller drives real libsumo trains on small generated lines."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from fixed_authority import FixedAuthority

from capacity.braking.ieee1698 import sbd_distance_m
from capacity.run.engine import Engine, run_study
from capacity.run.executors import LocalExecutor
from capacity.run.plans import run_spec, sbd_of
from capacity.run.spec import RunSpec
from capacity.run.store import RunStore
from capacity.run.sweep import plans_of
from capacity.study.load import QUICKSTART
from capacity.study.schema import Study
from capacity_cli import main
from traci_control.schemes import FixedBlock
from traci_control.simulation import Simulation, make_scheme, run, sumo_session
from traci_control.worker import simulate

pytestmark = pytest.mark.integration


def make_study(*, spacing_m: float = 3000.0, n_stations: int = 2, stopping: bool = False,
               trains: int = 1, directions: tuple[str, ...] = ("up",),
               **extra: Any) -> Study:
    """A short line: ``n_stations`` stations ``spacing_m`` apart, LRV trains, both schemes."""
    raw: dict[str, Any] = {
        "network": {"n_stations": n_stations, "station_spacing_m": spacing_m,
                    "exit_track_m": 1500.0},
        "timetable": {"trains_per_direction": trains, "dwell_s": 20.0,
                      "directions": list(directions), "stop_at_stations": stopping},
        "schemes": [{"type": "fixed-block"}, {"type": "moving-block-worst-case"}],
    }
    raw.update(extra)
    return Study.model_validate(raw)


def spec_for(study: Study, kind: str, headway_s: float, trains: int | None = None) -> RunSpec:
    plan = next(p for p in plans_of(study) if p.kind == kind)
    return run_spec(study, plan, headway_s, trains)


def drive_to_fixed_ma(spec: RunSpec, ma_offset_m: float, steps: int) -> tuple[list[float], float]:
    """Front positions of one train driven towards a fixed MA; returns (fronts, MA)."""
    with sumo_session(spec) as tracks:
        ma_m = tracks["up"].stations[0].stop_pos_m + ma_offset_m
        sim = Simulation(spec, tracks, {"up": FixedAuthority(ma_m)})
        fronts = []
        for _ in range(steps):
            sim.step()
            fronts.append(sim.controller.train("up_000").front_m)
        return fronts, ma_m


def test_single_train_stops_within_1_m_of_a_fixed_ma() -> None:
    """Service braking to a fixed MA ends standing less than 1 m before it, never past it."""
    spec = spec_for(make_study(), "fixed-block", 600.0, trains=1)
    fronts, ma_m = drive_to_fixed_ma(spec, 1500.0, 300)
    assert max(fronts) <= ma_m
    assert 0.0 <= ma_m - fronts[-1] < 1.0
    assert fronts[-1] == pytest.approx(fronts[-30], abs=1e-6)  # standing for 30 s


def test_sbd_supervised_train_keeps_the_sbd_at_standstill() -> None:
    """Under worst-case SBD supervision the train stops short of the MA by about SBD(0)."""
    spec = spec_for(make_study(), "moving-block-worst-case", 600.0, trains=1)
    fronts, ma_m = drive_to_fixed_ma(spec, 1500.0, 300)
    stepped = replace(spec.sbd, reaction_time_s=spec.sbd.reaction_time_s + spec.step_length_s)
    gap_m = ma_m - fronts[-1]
    assert max(fronts) <= ma_m
    assert float(sbd_distance_m(0.0, spec.sbd)) <= gap_m
    assert gap_m <= float(sbd_distance_m(0.5, stepped))


@pytest.mark.parametrize("kind", ["fixed-block", "moving-block-worst-case"])
def test_two_trains_never_collide(kind: str) -> None:
    """A follower sent 40 s behind its leader over three stations keeps clear of its tail."""
    study = make_study(n_stations=3, spacing_m=1500.0, stopping=True, trains=2)
    spec = spec_for(study, kind, 40.0)
    min_gap_m = math.inf
    with sumo_session(spec) as tracks:
        sim = Simulation(spec, tracks)
        while not sim.done:
            sim.step()
            if sim.controller.active == 2:
                lead, follow = (sim.controller.train(v) for v in ("up_000", "up_001"))
                min_gap_m = min(min_gap_m, lead.front_m - spec.stock.length_m - follow.front_m)
    assert 0.0 < min_gap_m < 1000.0  # close enough to interact, never overlapping


@pytest.mark.parametrize("kind", ["fixed-block", "moving-block-worst-case"])
def test_follower_is_delayed_but_completes(kind: str) -> None:
    """Both trains complete; at 40 s headway the follower runs longer than the leader."""
    study = make_study(n_stations=3, spacing_m=1500.0, stopping=True, trains=2)
    records = run(spec_for(study, kind, 40.0))
    times = records.run_time_frame().set_index("train")["run_time_s"]
    assert set(times.index) == {"up_000", "up_001"}
    assert times["up_001"] > times["up_000"]
    passages = records.passage_frame()
    assert len(passages) == 6 and passages["arrive_s"].notna().sum() == 4


def test_moving_block_plain_track_matches_appendix_c(tmp_path: Path) -> None:
    """No stations: simulated moving-block TPH within 5 % of 3600 v / (L + SBD(v))."""
    study = make_study(spacing_m=8000.0, trains=6,
                       sweep={"coarse_headways_s": [40.0, 50.0, 60.0, 70.0, 80.0],
                              "resolution_s": 1.0, "tolerance": 0.01},
                       simulation={"jobs": 2})
    study = study.model_copy(update={"schemes": study.schemes[1:]})
    engine = Engine(RunStore(tmp_path), LocalExecutor(2, simulate), "test", progress=lambda _: None,
                    report_runs=False)
    ((_point, result),) = run_study(study, engine).results
    sbd_m = float(sbd_distance_m(study.network.mas_mps, sbd_of(study)))
    analytic_s = (study.rolling_stock.length_m + sbd_m) / study.network.mas_mps
    assert result.status == "ok"
    assert result.tph_analytic == pytest.approx(3600.0 / analytic_s)
    assert result.tph == pytest.approx(result.tph_analytic, rel=0.05)


def run_cli(tmp_path: Path, study_toml: str) -> tuple[int, Path]:
    """``capacity run`` on a study written into tmp_path; (exit code, output folder)."""
    study_file = tmp_path / "study.toml"
    study_file.write_text(study_toml, encoding="utf-8")
    out = tmp_path / "out"
    return main(["run", str(study_file), "--out", str(out)]), out


def test_capacity_run_end_to_end(tmp_path: Path) -> None:
    """`capacity run` on a 4-station line writes CSVs and chart; moving block beats fixed."""
    code, out = run_cli(tmp_path,
        'name = "short"\n[network]\nn_stations = 4\n'
        '[timetable]\ntrains_per_direction = 6\ndwell_s = 20.0\n'
        '[[schemes]]\ntype = "fixed-block"\n[[schemes]]\ntype = "moving-block-worst-case"\n'
        '[sweep]\ncoarse_headways_s = [60.0, 120.0, 180.0, 240.0]\nresolution_s = 2.0\n'
        '[simulation]\njobs = 2\n')
    assert code == 0
    summary = pd.read_csv(out / "summary.csv").set_index("scheme")
    assert {"min_headway_s", "tph", "tph_analytic"} <= set(summary.columns)
    assert np.isfinite(summary["tph"]).all() and (summary["tph"] > 0).all()
    assert summary.loc["moving-block-worst-case", "tph"] > summary.loc["fixed-block", "tph"]
    assert (out / "headway.png").stat().st_size > 10_000
    sbd = pd.read_csv(out / "sbd_breakdown.csv").set_index("part")
    assert sbd.loc["total", "distance_ft"] == pytest.approx(3530.0, rel=0.005)  # §3.2 eq 6
    runs = pd.read_csv(out / "runs.csv")
    unimpeded = runs[(runs["scheme"] == "fixed-block") & (runs["purpose"] == "unimpeded")]
    (key,) = unimpeded["key"]
    assert (out / "runs" / key / "passages.csv").is_file()


def test_sbd_assuming_more_braking_than_the_train_has_is_caught(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An SBD braking at 6 m/s² lets the curve outrun the train's brakes: exit 1, logged."""
    code, out = run_cli(tmp_path,
        'name = "unsafe"\n[network]\nn_stations = 3\n[timetable]\ntrains_per_direction = 3\n'
        '[sbd]\nbrake_rate_mps2 = 6.0\nreaction_time_s = 0.0\n'
        '[[schemes]]\ntype = "moving-block-worst-case"\n'
        '[sweep]\ncoarse_headways_s = [30.0, 60.0]\n[simulation]\njobs = 1\n')
    assert code == 1
    assert "run(s) failed" in capsys.readouterr().err
    logs = [p.read_text() for p in (out / "runs").glob("*.failed/error.log")]
    assert logs and all("SafetyViolation" in log for log in logs)
    assert all("permitted speed" in log or "movement authority" in log for log in logs)


def test_fixed_block_blocks_are_the_network_signals() -> None:
    """Study signal positions become rail_signal nodes; the controller's blocks start there."""
    study = make_study(n_stations=3, spacing_m=1500.0, stopping=True, trains=2,
                       schemes=[{"type": "fixed-block",
                                 "signal_positions_m": [0.0, 600.0, 1200.0, 2000.0]}])
    spec = spec_for(study, "fixed-block", 60.0)
    with sumo_session(spec) as tracks:
        track = tracks["up"]
        scheme = make_scheme(spec.scheme, track)
    stop_m = track.stations[0].stop_pos_m
    # chainage offsets from the starter, 1 m past the stop; + 0.1 m per junction passed
    expected_m = [stop_m + 1.1, stop_m + 601.2, stop_m + 1201.3, stop_m + 2001.5]
    assert track.signal_positions_m == pytest.approx(expected_m, abs=1e-6)
    assert isinstance(scheme, FixedBlock)
    assert scheme.boundaries_m == (*track.signal_positions_m, track.length_m)
    assert len(run(spec).run_times) == 2


# --- statistical and adhesion-aware moving block (Thurston 2012 ch. 5-7) ---------------------

SBD_DIR = QUICKSTART.parent / "sbd"
STATISTICAL = {"type": "moving-block-statistical",
               "sbd_config": str(SBD_DIR / "thurston_table2.toml")}
ADHESION = {"type": "moving-block-adhesion", "sbd_config": str(SBD_DIR / "thurston_table5.toml")}


def test_statistical_train_stops_short_by_its_sbd_at_standstill() -> None:
    """Statistical supervision stops a train short of a fixed MA by SBD(0) .. SBD(2 speed steps)."""
    spec = spec_for(make_study(schemes=[STATISTICAL]), "moving-block-statistical", 600.0, 1)
    assert spec.scheme.sbd_table is not None
    fronts, ma_m = drive_to_fixed_ma(spec, 1500.0, 300)
    assert max(fronts) <= ma_m
    table = spec.scheme.sbd_table
    # it creeps at the first tabulated speed (0.1 m/s) until SBD(0.1 m/s) no longer fits
    assert table.min_distance_m <= ma_m - fronts[-1] <= table.distances_m[2]


@pytest.mark.parametrize("scheme", [STATISTICAL, ADHESION], ids=["statistical", "adhesion"])
def test_new_schemes_follow_without_collision_or_overrun(scheme: dict[str, str]) -> None:
    """Three trains 40 s apart over three stations: no collision, approaches seen, no overrun."""
    study = make_study(n_stations=3, spacing_m=2000.0, stopping=True, trains=3, schemes=[scheme])
    records = run(spec_for(study, scheme["type"], 40.0))
    assert len(records.run_times) == 3
    assert len(records.approaches) > 0
    assert records.overruns == 0 and records.min_margin_m > 0.0


def _final_map(rain_start_s: float | None) -> np.ndarray:
    study = make_study(n_stations=3, spacing_m=2000.0, stopping=True, trains=3,
                       schemes=[{**ADHESION, "rain_start_s": rain_start_s}],
                       adhesion={"rain_ramp_s": 0.0})
    spec = spec_for(study, "moving-block-adhesion", 60.0)
    with sumo_session(spec) as tracks:
        sim = Simulation(spec, tracks)
        while not sim.done:
            sim.step()
        loop = sim.systems.adhesion
        assert loop is not None and loop.observations > 0
        stations = tracks["up"].stations
        segment_m = loop.maps["up"].rules.segment_m
        covered = slice(int(stations[0].stop_pos_m // segment_m),
                        int(stations[-1].stop_pos_m // segment_m))
        return loop.maps["up"].mu[covered]


def test_rain_reaches_the_map_from_the_trains() -> None:
    """Dry: the trains map about 0.2 along the line; in rain their reports bring it below 0.1."""
    dry, wet = _final_map(None), _final_map(0.0)
    assert np.median(dry) == pytest.approx(0.20, abs=0.02)
    assert np.max(wet) < 0.10


def test_rail_greasier_than_the_sbd_assumes_shows_as_overruns() -> None:
    """mu = 0.02 (0.2 m/s², below the SBD's 0.39): overruns and a negative margin are recorded."""
    study = make_study(n_stations=3, spacing_m=2000.0, stopping=True, trains=3,
                       schemes=[{"type": "moving-block-worst-case"}], adhesion={"mu_dry": 0.02})
    records = run(spec_for(study, "moving-block-worst-case", 40.0))
    assert records.overruns > 0 and records.min_margin_m < 0.0
    assert records.brake_limited_steps > 0
