"""Each train's statistical and adhesion SBD (Thurston 2012 ch. 5-7) made from its SBD CONFIG and
the train itself (capacity.study.statistical_sources, capacity.run.statistical_plans): its own
braking and acceleration, the overrides on top, the CONFIG's (Thurston's LRV's) values borrowed
-- and said so -- where the train has none; the quickstart's LRV keeps Tables 2 and 5 exactly."""

from __future__ import annotations

import contextlib
import dataclasses
import io
from pathlib import Path
from typing import Final

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from capacity.braking.ieee1698 import sbd_distance_m
from capacity.braking.sbd_table import adhesion_tables, statistical_table
from capacity.braking.statistical import exceedance_curve_m
from capacity.model.stock import BUILT_IN_STOCK, RollingStock
from capacity.output.sbd_parameters import sbd_parameters_frame, sbd_parameters_text
from capacity.run.onboard_models import make_authorities
from capacity.run.plans import run_spec, sbd_warnings
from capacity.run.spec import MAX_SPEED_FACTOR, SchemePlan
from capacity.run.statistical_plans import statistical_sbds
from capacity.run.sweep import plans_of, separation_m
from capacity.study.load import QUICKSTART, load_study
from capacity.study.sbd_config import load_sbd_study
from capacity.study.sbd_sources import train_sbd
from capacity.study.schema import Study
from capacity.study.statistical_sources import BORROWED, statistical_sbd
from capacity_cli import main

SBD_DIR: Final = QUICKSTART.parent / "sbd"
TABLE2: Final = load_sbd_study(SBD_DIR / "thurston_table2.toml")
TABLE5: Final = load_sbd_study(SBD_DIR / "thurston_table5.toml")
LRV: Final = BUILT_IN_STOCK["lrv"]()
MAS_MPS: Final = 22.352  # the quickstart's 50 mph
#: Issue 13's tram: 1.2 m/s^2 service, 2.5 m/s^2 emergency, 1.0 m/s^2 guaranteed (custom).
TRAM_STUDY: Final = """\
name = "tram"
[network]
mas_mps = "70 km/h"
n_stations = 4
station_spacing_m = 1600
[rolling_stock]
name = "custom"
length_m = 40
max_accel_mps2 = 1.3
service_decel_mps2 = 1.2
emergency_decel_mps2 = 2.5
mass_kg = 60000
guaranteed_decel_mps2 = {guaranteed}
{extra}
[[schemes]]
type = "{kind}"
sbd_config = "{config}"
"""


def _tram(tmp_path: Path, guaranteed: float = 1.0, extra: str = "",
          config: Path = SBD_DIR / "thurston_table2.toml",
          kind: str = "moving-block-statistical") -> Study:
    path = tmp_path / f"tram_{guaranteed:g}.toml"
    path.write_text(TRAM_STUDY.format(guaranteed=guaranteed, extra=extra, config=config,
                                      kind=kind), encoding="utf-8")
    return load_study(path)


def _tram_stock(guaranteed: float, accel: float = 1.3) -> RollingStock:
    return RollingStock("custom", 40.0, accel, 1.2, 2.5, 6e4, guaranteed_decel_mps2=guaranteed)


def test_the_quickstart_s_tables_are_tables_2_and_5_unchanged() -> None:
    """The quickstart's train is the LRV the CONFIGs are for: its statistical model is Table
    2's as the CONFIG gives it, its adhesion model Table 5's capped at its emergency rate (what
    the plans took before they were made the train's), so its tables are the same -- and so
    its SBDs at the MAS: 931.23 m statistical, 363.31 m adhesion on dry rail, 853.42 m in rain
    (Table 2's 3019 ft is the paper rule; these are the exceedance rule plus the 1 s step)."""
    study = load_study(QUICKSTART)
    statistical, dry, rain = plans_of(study)[2:]
    target2, target5 = TABLE2.target_probability, TABLE5.target_probability
    top = MAS_MPS * MAX_SPEED_FACTOR
    assert statistical.sbd_table == statistical_table(TABLE2.model, target2, top, 1.0)
    capped = dataclasses.replace(TABLE5.model, adhesion=dataclasses.replace(
        TABLE5.model.adhesion, max_decel_mps2=LRV.emergency_decel_mps2))
    assert dry.adhesion_tables == rain.adhesion_tables == adhesion_tables(capped, target5, top,
                                                                          1.0)
    assert (statistical.mix_sbd_tables, dry.mix_adhesion_tables) == ((), ())
    assert "mix_sbd_tables" not in repr(statistical)  # the run keys stay what they were
    got = [separation_m(study, p) for p in (statistical, dry, rain)]
    assert got == pytest.approx([931.23, 363.31, 853.42], abs=0.01)


def test_the_lrv_takes_nothing_from_another_train() -> None:
    for config in (TABLE2, TABLE5):
        s = statistical_sbd(config, LRV, train_sbd(LRV), ("lrv",), "x", mapped=True)
        assert s.borrowed == () and s.conflicts == ()
        assert s.model.base == config.model.base and s.model.factors == config.model.factors
    assert sbd_warnings(load_study(QUICKSTART)) == []


def _statistical_at_mas_m(study: Study) -> float:
    plan = next(p for p in plans_of(study) if p.sbd_table is not None)
    return separation_m(study, plan)


def test_the_tram_s_statistical_sbd_follows_its_braking(tmp_path: Path) -> None:
    """Issue 13's acceptance for the statistical SBD: at its 70 km/h MAS the tram, braking at
    its guaranteed 1.0 m/s^2 and running away at its 1.3 m/s^2, needs 408 m, not the 742 m of
    Table 2 with the LRV's 0.39 m/s^2; a stronger guaranteed rate shortens it, a weaker one
    lengthens it."""
    study = _tram(tmp_path)
    mas_mps = study.network.mas_mps
    lrv_m = statistical_table(TABLE2.model, TABLE2.target_probability,
                              mas_mps * MAX_SPEED_FACTOR, 1.0).distance_at_m(mas_mps)
    tram_m = _statistical_at_mas_m(study)
    assert lrv_m == pytest.approx(742.4, abs=0.1) and tram_m == pytest.approx(408.4, abs=0.1)
    stronger, weaker = (_statistical_at_mas_m(_tram(tmp_path, g)) for g in (2.0, 0.5))
    assert stronger < tram_m < weaker < lrv_m


@settings(max_examples=30, deadline=None)
@given(guaranteed=st.floats(0.2, 2.5), accel=st.floats(0.2, 2.0),
       reaction_s=st.none() | st.floats(0.5, 10.0), overspeed_mps=st.none() | st.floats(0.0, 3.0))
def test_the_statistical_sbd_never_exceeds_the_worst_case(
        guaranteed: float, accel: float, reaction_s: float | None, overspeed_mps: float | None
) -> None:
    """Thurston 2012 ch. 5's point: at every speed a train's statistical SBD (Table 2 made its
    own) is at most its worst-case SBD, whatever its rates and overrides -- a distribution never
    goes beyond the worst case it is bounded by."""
    stock = _tram_stock(guaranteed, accel)
    overrides = {k: v for k, v in (("reaction_time_s", reaction_s),
                                   ("overspeed_mps", overspeed_mps)) if v is not None}
    worst = train_sbd(stock, overrides)
    s = statistical_sbd(TABLE2, stock, worst, ("custom",), "x", mapped=False)
    speeds = np.linspace(0.0, 35.0, 36)
    statistical_m = exceedance_curve_m(s.model, speeds, TABLE2.target_probability)
    assert np.all(statistical_m <= sbd_distance_m(speeds, worst.parameters) + 1e-9)


def test_a_distribution_beyond_the_worst_case_is_cut_to_it() -> None:
    """[sbd] reaction_time_s = 3.2 s: Figure 25's 3.5 s and 4.0 s become 3.2 s (p 0.3 + 0.1)."""
    stock = _tram_stock(1.0)
    s = statistical_sbd(TABLE2, stock, train_sbd(stock, {"reaction_time_s": 3.2}), ("custom",),
                        "x", mapped=False)
    reaction = s.model.factor("reaction_time_s")
    assert reaction is not None and reaction.values == (3.0, 3.2)
    assert reaction.masses == pytest.approx((0.6, 0.4))
    assert "cut at the train's worst case" in s.factor_sources["reaction_time_s"]


def test_a_config_for_the_train_is_its_own_and_overrides_still_win(tmp_path: Path) -> None:
    """A CONFIG naming the tram (train = "custom") gives its own values: none borrowed but the
    §3.2 defaults it leaves out; its braking rate beats the stock's (and is warned of as
    differing), a study [sbd] override beats both."""
    text = (SBD_DIR / "thurston_table2.toml").read_text(encoding="utf-8")
    own = tmp_path / "tram_table2.toml"
    own.write_text(text.replace('train = "lrv"', 'train = "custom"')
                   .replace("reaction_s = 8.0", "reaction_s = 5.0"), encoding="utf-8")
    study = _tram(tmp_path, config=own)
    (s,) = statistical_sbds(study)
    assert s.model.base.reaction_time_s == 5.0 and s.model.base.brake_rate_mps2 != 1.0
    assert s.borrowed == ("build_up_fraction",)
    assert s.conflicts == ("runaway_accel_mps2", "brake_rate_mps2")  # 0.89 / 0.39 not 1.3 / 1.0
    assert any("differ from the train's own" in w for w in sbd_warnings(study))
    (overridden,) = statistical_sbds(_tram(tmp_path, extra="[sbd]\nbrake_rate_mps2 = 1.1",
                                           config=own))
    assert overridden.model.base.brake_rate_mps2 == 1.1
    assert overridden.conflicts == ("runaway_accel_mps2",)


def test_validate_warns_when_the_tram_runs_on_the_lrv_s_values(tmp_path: Path) -> None:
    """One line on stderr of the statistical SBD, naming the borrowed values and distributions."""
    study = _tram(tmp_path)
    path = tmp_path / "tram_1.toml"
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(["validate", str(path)]) == 0
    lines = [line for line in err.getvalue().splitlines() if "SBD" in line]
    assert len(lines) == 1 and lines[0].startswith("warning: ")
    assert "its statistical SBD thurston_table2 (moving-block-statistical) takes" in lines[0]
    assert "reaction_time_s distribution" in lines[0] and "'lrv'" in lines[0]
    assert sbd_warnings(study) == [lines[0].split(": ", 2)[2]]


def test_the_table_lists_every_statistical_parameter_with_its_source(tmp_path: Path) -> None:
    study = _tram(tmp_path)
    frame = sbd_parameters_frame(study.train_sbds(), statistical_sbds(study))
    stat = frame[frame["sbd"] == "thurston_table2 (moving-block-statistical)"]
    assert len(stat) == 10 + 3  # the ten parameters, three distributions
    rows = stat.set_index(["parameter", "distribution"])
    assert rows.loc[("brake_rate_mps2", ""), "source"] == "the train: guaranteed_decel_mps2"
    runaway = stat[stat["distribution"] != ""].set_index("parameter").loc["runaway_accel_mps2"]
    assert runaway["distribution"] == "0 (1), 1.3 (1e-07)"  # Figure 26 at the tram's 1.3
    assert runaway["source"].startswith(BORROWED) and "scaled" in runaway["source"]
    text = sbd_parameters_text(frame)
    assert "custom in thurston_table2 (moving-block-statistical): the train: " \
           "guaranteed_decel_mps2: brake_rate_mps2 1" in text


def test_the_tram_s_adhesion_sbd_brakes_within_its_own_brakes(tmp_path: Path) -> None:
    """Table 5 for the tram: H+I at most its 2.5 m/s^2 emergency rate, G at the CONFIG's
    4.1 mphps (within it; borrowed), no use for a braking rate; the mapped adhesion, the
    rail's, is no train's value."""
    study = _tram(tmp_path, config=SBD_DIR / "thurston_table5.toml",
                  kind="moving-block-adhesion")
    (s,) = statistical_sbds(study)
    assert s.model.adhesion is not None and s.model.adhesion.max_decel_mps2 == 2.5
    assert s.model.adhesion.build_up_rate_mps2 == TABLE5.model.adhesion.build_up_rate_mps2
    assert s.adhesion_sources["max_decel_mps2"] == "the train: emergency_decel_mps2"
    assert "brake_rate_mps2" not in s.sources  # adhesion braking replaces parts H+I's rate
    assert "build_up_rate_mps2" in s.borrowed and "mu distribution" not in s.borrowed
    weak = _tram_stock(1.0)
    weak = dataclasses.replace(weak, emergency_decel_mps2=1.5, guaranteed_decel_mps2=1.0)
    capped = statistical_sbd(TABLE5, weak, train_sbd(weak), ("custom",), "x", mapped=True)
    assert capped.model.adhesion is not None and capped.model.adhesion.build_up_rate_mps2 == 1.5


def test_each_type_of_a_mix_has_its_own_statistical_table() -> None:
    """An LRV and a tram in one mix: each on-board model supervises on its own table."""
    study = Study.model_validate({
        "stocks": {"tram": {"name": "custom", "length_m": 40, "max_accel_mps2": 1.3,
                            "service_decel_mps2": 1.2, "emergency_decel_mps2": 2.5,
                            "mass_kg": 6e4, "guaranteed_decel_mps2": 1.0}},
        "timetable": {"mix": ["rolling_stock", "tram"]},
        "schemes": [{"type": "moving-block-statistical",
                     "sbd_config": str(SBD_DIR / "thurston_table2.toml")}],
    })
    plan: SchemePlan = plans_of(study)[0]
    lrv_table, tram_table = plan.mix_sbd_tables
    assert lrv_table == plan.sbd_table and tram_table.distance_at_m(20.0) < lrv_table.distance_at_m(
        20.0)
    lrv, tram = make_authorities(run_spec(study, plan, 120.0))
    assert lrv.permitted_speed_mps(400.0) < tram.permitted_speed_mps(400.0)
    assert [s.train for s in statistical_sbds(study)] == ["lrv", "tram"]


@pytest.mark.integration
@pytest.mark.parametrize("config", ["thurston_table2", "thurston_table5"])
def test_a_mix_runs_on_its_types_own_tables(config: str) -> None:
    """Real libsumo: LRVs and trams alternating over three stations, each type supervised on
    its own statistical (adhesion) tables: all arrive, no overrun, every margin positive."""
    from traci_control.simulation import run

    kind = "moving-block-statistical" if config == "thurston_table2" else "moving-block-adhesion"
    study = Study.model_validate({
        "network": {"n_stations": 3, "station_spacing_m": 2000.0, "exit_track_m": 1500.0},
        "stocks": {"tram": {"name": "custom", "length_m": 40, "max_accel_mps2": 1.3,
                            "service_decel_mps2": 1.2, "emergency_decel_mps2": 2.5,
                            "mass_kg": 6e4, "guaranteed_decel_mps2": 1.0}},
        "timetable": {"trains_per_direction": 4, "dwell_s": 20.0, "directions": ["up"],
                      "mix": ["rolling_stock", "tram"]},
        "schemes": [{"type": kind, "sbd_config": str(SBD_DIR / f"{config}.toml")}],
    })
    records = run(run_spec(study, plans_of(study)[0], 40.0))
    assert len(records.run_times) == 4
    assert records.overruns == 0 and records.min_margin_m > 0.0
