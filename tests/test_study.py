"""Study files: the quickstart validates; each user mistake is one StudyError naming file, field."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import get_args

import pytest

from capacity.core.errors import StudyError
from capacity.core.units import mph_to_mps
from capacity.model.stock import BUILT_IN_STOCK, RollingStock, lrv
from capacity.study.load import QUICKSTART, load_study
from capacity.study.schema import Study
from capacity.study.schemes import (
    FixedBlockConfig,
    MovingBlockAdhesionConfig,
    MovingBlockConfig,
    MovingBlockStatisticalConfig,
    scheme_label,
)
from capacity.study.stock import STOCK_FIELDS, StockConfig, StockName, stock_from_config

ONE_SCHEME = '[[schemes]]\ntype = "fixed-block"\n'


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def study_error(path: Path) -> StudyError:
    with pytest.raises(StudyError) as info:
        load_study(path)
    return info.value


def test_quickstart_validates() -> None:
    """studies/quickstart.toml loads with the values it states."""
    study = load_study(QUICKSTART)
    assert study.name == "quickstart"
    assert [scheme_label(s) for s in study.schemes] == [
        "fixed-block",
        "moving-block-worst-case",
        "moving-block-statistical",
        "moving-block-adhesion",
        "moving-block-adhesion-rain",
    ]
    fixed, moving, statistical, dry, rain = study.schemes
    assert isinstance(fixed, FixedBlockConfig) and fixed.aspects == 3
    assert isinstance(moving, MovingBlockConfig) and moving.margin_m == 0.0
    assert isinstance(statistical, MovingBlockStatisticalConfig)
    assert Path(statistical.sbd_config) == QUICKSTART.parent / "sbd" / "thurston_table2.toml"
    assert isinstance(dry, MovingBlockAdhesionConfig) and dry.rain_start_s is None
    assert isinstance(rain, MovingBlockAdhesionConfig) and rain.rain_start_s == 0.0
    assert study.adhesion is not None and len(study.adhesion.zones) == 3
    # the line and train of its comments (Thurston 2012 Appendix C, §3.2)
    assert study.network.n_stations == 16
    assert study.network.station_spacing_m == 1609.344  # 1 mile
    assert study.network.mas_mps == 22.352  # 50 mph
    assert study.rolling_stock.length_m == 243.84  # 800 ft


def test_minimal_study_takes_the_defaults() -> None:
    """One scheme is all a study needs; everything else has a default."""
    minimal = Study.model_validate({"schemes": [{"type": "fixed-block"}]})
    assert minimal.network.name == "lrt-line"
    assert minimal.sweep.resolution_s == 1.0


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        pytest.param('[network]\nname = "lrt-lime"\n' + ONE_SCHEME,
                     "network.name", ["lrt-line"], id="unknown network"),
        pytest.param('[[schemes]]\ntype = "cbtc"\n',
                     "schemes[0].type", ["cbtc"], id="unknown scheme type"),
        pytest.param('[rolling_stock]\nservice_decel_mps2 = 0.0\n' + ONE_SCHEME,
                     "rolling_stock.service_decel_mps2", ["greater than 0"], id="zero decel"),
        pytest.param('[rolling_stock]\nservice_decel_mps2 = -0.4\n' + ONE_SCHEME,
                     "rolling_stock.service_decel_mps2", ["greater than 0"], id="negative decel"),
        pytest.param('[rolling_stock]\nservice_decel_mps2 = inf\n' + ONE_SCHEME,
                     "rolling_stock.service_decel_mps2", ["finite"], id="infinite decel"),
        pytest.param('[sbd]\nbrake_rate_mps2 = 0.0\n' + ONE_SCHEME,
                     "sbd.brake_rate_mps2", ["greater than 0"], id="zero brake rate"),
        pytest.param('[sbd]\nbrake_rate_mps2 = -1.0\n' + ONE_SCHEME,
                     "sbd.brake_rate_mps2", ["greater than 0"], id="negative brake rate"),
        pytest.param('[sweep]\ncoarse_headways_s = [0.0, 90.0]\n' + ONE_SCHEME,
                     "sweep.coarse_headways_s[0]", ["greater than 0"], id="zero headway"),
        pytest.param('[sweep]\ncoarse_headways_s = [60.0, -90.0]\n' + ONE_SCHEME,
                     "sweep.coarse_headways_s[1]", ["greater than 0"], id="negative headway"),
        pytest.param('[sweep]\ncoarse_headways_s = [120.0, 90.0]\n' + ONE_SCHEME,
                     "sweep.coarse_headways_s", ["strictly increasing"], id="unsorted headways"),
        pytest.param('[sweep]\ncoarse_headways_s = [90.0, 90.0]\n' + ONE_SCHEME,
                     "sweep.coarse_headways_s", ["strictly increasing"], id="repeated headway"),
        pytest.param('[sweep]\ntolerance = 1.5\n' + ONE_SCHEME,
                     "sweep.tolerance", ["less than 1"], id="tolerance above 1"),
        pytest.param('[sweep]\ntolerance = 0.0\n' + ONE_SCHEME,
                     "sweep.tolerance", ["greater than 0"], id="zero tolerance"),
        pytest.param('[sweep]\ntolerence = 0.05\n' + ONE_SCHEME,
                     "sweep.tolerence", ["Extra inputs"], id="unknown key in a table"),
        pytest.param('nmae = "typo"\n' + ONE_SCHEME,
                     "nmae", ["Extra inputs"], id="unknown top-level key"),
        pytest.param('[[schemes]]\ntype = "fixed-block"\nblock_lenght_m = 900.0\n',
                     "schemes[0].block_lenght_m", ["Extra inputs"], id="unknown key in a scheme"),
        pytest.param(ONE_SCHEME + ONE_SCHEME,
                     "schemes[1].label", ["duplicate", "fixed-block"], id="duplicate labels"),
        pytest.param(ONE_SCHEME + '[[schemes]]\ntype = "moving-block-worst-case"\n'
                     'label = "fixed-block"\n',
                     "schemes[1].label", ["duplicate"], id="label equal to another type"),
        pytest.param('[[schemes]]\ntype = "fixed-block"\nblock_length_m = 1000.0\n'
                     'signal_positions_m = [0.0, 1000.0]\n',
                     "schemes[0]", ["block_length_m", "signal_positions_m"], id="both layouts"),
        pytest.param('[[schemes]]\ntype = "fixed-block"\naspects = 5\n',
                     "schemes[0].aspects", ["2, 3 or 4"], id="five aspects"),
        pytest.param('[[schemes]]\ntype = "moving-block-worst-case"\nmargin_m = -1.0\n',
                     "schemes[0].margin_m", ["greater than or equal to 0"], id="negative margin"),
        pytest.param('[[schemes]]\ntype = "moving-block-worst-case"\nroute_setting_s = 10\n',
                     "schemes[0].route_setting_s", ["only a fixed-block scheme",
                                                    "moving-block-worst-case"],
                     id="route setting time on moving block"),
        pytest.param(ONE_SCHEME + '[[schemes]]\ntype = "moving-block-etcs"\nrelease = "route"\n',
                     "schemes[1].release", ["only a fixed-block scheme", "moving-block-etcs"],
                     id="route release on moving block"),
        pytest.param('[[schemes]]\ntype = "fixed-block"\nroute_setting_s = -5\n',
                     "schemes[0].route_setting_s", ["greater than or equal to 0"],
                     id="negative route setting time"),
        pytest.param('[[schemes]]\ntype = "fixed-block"\nrelease = "whole"\n',
                     "schemes[0].release", ["'whole'", "'sectional' or 'route'"],
                     id="unknown release"),
        pytest.param('name = "no_schemes"\n', "schemes", ["required"], id="no schemes"),
        pytest.param('[timetable]\nheadway_s = "three minutes"\n' + ONE_SCHEME,
                     "timetable.headway_s", ["number", "min"], id="text for a number"),
        pytest.param('[timetable]\nheadway_s = "3 m"\n' + ONE_SCHEME,
                     "timetable.headway_s", ["length, not a time", "min"], id="metres for a time"),
        pytest.param('[rolling_stock]\nname = "tgv"\n' + ONE_SCHEME,
                     "rolling_stock.name", ["'tgv'", "'emu'", "'custom'"], id="unknown stock"),
        pytest.param('[rolling_stock]\nname = "custom"\nlength_m = 100.0\n' + ONE_SCHEME,
                     "rolling_stock", ["missing max_accel_mps2", "mass_kg"], id="custom, partial"),
        pytest.param('[rolling_stock]\nname = "emu"\nemergency_decel_mps2 = "0.5 m/s^2"\n'
                     + ONE_SCHEME, "rolling_stock", ["emergency_decel_mps2 (0.5)", ">="],
                     id="emergency below service"),
    ],
)
def test_bad_input_names_file_and_field(
    tmp_path: Path, text: str, field: str, words: list[str]
) -> None:
    """One StudyError whose one-line message starts with the file, then the field path."""
    path = write(tmp_path, text)
    err = study_error(path)
    message = str(err)
    assert err.path == str(path)
    assert err.field == field
    assert message.startswith(f"{path}: {field}: ")
    assert "\n" not in message
    for word in words:
        assert word in message


def test_missing_file(tmp_path: Path) -> None:
    """A study file that does not exist is named in the error."""
    path = tmp_path / "nowhere.toml"
    err = study_error(path)
    assert (err.path, err.field) == (str(path), "")
    assert str(err) == f"{path}: study file not found"


def test_folder_instead_of_file(tmp_path: Path) -> None:
    """A folder is not a study file."""
    err = study_error(tmp_path)
    assert str(err) == f"{tmp_path}: study file not found"


def test_malformed_toml_gives_the_line(tmp_path: Path) -> None:
    """A TOML syntax error names the file and the line and column of the problem."""
    path = write(tmp_path, 'name = "x"\n[sweep\ntolerance = 0.1\n')
    err = study_error(path)
    assert err.field == ""
    assert str(err).startswith(f"{path}: malformed TOML: ")
    assert "line 2" in str(err)
    assert "\n" not in str(err)


def test_undecodable_file(tmp_path: Path) -> None:
    """Bytes that are not UTF-8 give a StudyError, not a UnicodeDecodeError."""
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "Zürich"\n'.encode("latin-1") + ONE_SCHEME.encode())
    err = study_error(path)
    assert str(err).startswith(f"{path}: cannot read: ")


def test_quickstart_with_units_is_the_same_study(tmp_path: Path) -> None:
    """The quickstart's SI numbers written with their units give an identical study."""
    text = QUICKSTART.read_text(encoding="utf-8")
    for si, with_unit in [("1609.344", '"1 mi"'), ("22.352", '"50 mph"'),
                          ("243.84", '"800 ft"'), ("1200.0", '"1.2 km"'),
                          ("rain_ramp_s = 300.0", 'rain_ramp_s = "5 min"')]:
        assert si in text
        text = text.replace(si, with_unit, 1)
    path = write(tmp_path, text)
    (tmp_path / "sbd").symlink_to(QUICKSTART.parent / "sbd")
    assert load_study(path).model_dump() == load_study(QUICKSTART).model_dump()


def test_plain_numbers_unchanged() -> None:
    """A plain number, or a string pydantic reads as one, is taken as SI exactly as before."""
    for value in (22.352, 22, "22.352"):
        study = Study.model_validate({"network": {"mas_mps": value},
                                      "schemes": [{"type": "fixed-block"}]})
        assert study.network.mas_mps == float(value)


# -- rolling stock library ------------------------------------------------------------------


def test_stock_names_are_the_library() -> None:
    """[rolling_stock] name takes every library entry, and "custom"."""
    assert set(get_args(StockName)) == {*BUILT_IN_STOCK, "custom"}


@pytest.mark.parametrize("name", list(BUILT_IN_STOCK))
def test_library_entry_takes_the_two_overrides(name: str) -> None:
    """Every entry accepts length_m and service_decel_mps2 (runspec calls it so)."""
    default = BUILT_IN_STOCK[name]()
    stock = BUILT_IN_STOCK[name](length_m=default.length_m * 2, service_decel_mps2=0.5)
    assert stock.length_m == default.length_m * 2
    assert stock.service_decel_mps2 == 0.5
    assert stock.emergency_decel_mps2 >= 0.5
    assert stock.mass_kg > default.mass_kg  # more cars


@pytest.mark.parametrize("name", list(BUILT_IN_STOCK))
def test_config_is_filled_from_the_library(name: str) -> None:
    """A library name alone gives its train, every value filled in; stock_from_config agrees."""
    config = StockConfig.model_validate({"name": name})
    stock = stock_from_config(config)
    assert stock == BUILT_IN_STOCK[name]()
    assert all(getattr(config, f) == getattr(stock, f) for f in STOCK_FIELDS)
    assert config.model_fields_set == {"name"}  # filled in, not given


def test_lrv_is_the_dissertation_train() -> None:
    """The default LRV: 800 ft (Appendix C), 2 mphps (§3.2 D), 0.88 mphps service (§3.2 H+I)."""
    config = Study.model_validate({"schemes": [{"type": "fixed-block"}]}).rolling_stock
    assert stock_from_config(config) == lrv()
    assert config.length_m == 243.84
    assert config.max_accel_mps2 == pytest.approx(0.89408)
    assert config.service_decel_mps2 == pytest.approx(0.3933952)


def test_emu_is_the_stated_assumption() -> None:
    """The generic 4-car EMU: 97 m, 1.0 / 0.9 / 1.3 m/s^2, 180 t, 0.9 m/s^2 guaranteed; 2 MW
    at the rail, 1.0 m/s^2 from a stand on level track."""
    stock = BUILT_IN_STOCK["emu"]()
    assert dataclasses.replace(stock, traction=None) == RollingStock(
        "emu", 97.0, 1.0, 0.9, 1.3, 180_000.0, guaranteed_decel_mps2=0.9)
    assert stock.traction is not None and stock.traction.effort.power_w == 2.0e6
    assert stock.accel_mps2(0.0) == pytest.approx(1.0, abs=1e-12)


def test_manifest_braking_follows_f311_table_f1() -> None:
    """Manifest freight: Table F1 shoe forces x F3.5.4 friction (PBEA v3.3), by hand."""
    # 70 cars x 4 axles, 70 % loaded: F_B,NOM = 280 (5870 x 0.7 + 5044 x 0.3) lbf
    f_nom_lbf = 280 * (5870 * 0.7 + 5044 * 0.3)
    w_lb = (70 * (0.7 * 110 + 0.3 * 30) + 2 * 208) * 2000  # cars + two 208 t locomotives
    eff_64 = 1.14 - 8.97 / 64  # F3.3.5
    bcp_emergency = 90 * 6 / 7  # F3.3.2.7: AR + ER + BC equalise from 90 psi
    eff_e = 1.14 - 8.97 / bcp_emergency
    stock = BUILT_IN_STOCK["manifest-freight"]()
    g = 9.80665
    assert stock.service_decel_mps2 == pytest.approx(f_nom_lbf * eff_64 * 0.255 / w_lb * g,
                                                     rel=1e-12)
    assert stock.emergency_decel_mps2 == pytest.approx(
        f_nom_lbf * bcp_emergency / 64 * eff_e * 0.255 / w_lb * g, rel=1e-12)
    assert stock.length_m == pytest.approx((2 * 74 + 70 * 60) * 0.3048)


@pytest.mark.parametrize("name", ["unit-freight", "unit-aluminum-coal", "manifest-freight",
                                  "intermodal-freight"])
def test_freight_is_plausible(name: str) -> None:
    """Freight trains: long, heavy, slow to accelerate (from a stand at most 0.3 m/s^2, the
    locomotives' adhesion; at 20 mph under 0.1 m/s^2, their power), braking 0.2-0.6 m/s^2."""
    stock = BUILT_IN_STOCK[name]()
    assert 1000 < stock.length_m < 2000
    assert 5e6 < stock.mass_kg < 2e7
    assert 0.1 < stock.max_accel_mps2 < 0.3
    assert 0.03 < stock.accel_mps2(mph_to_mps(20.0)) < 0.1
    assert 0.2 < stock.service_decel_mps2 < stock.emergency_decel_mps2 < 0.6


def test_custom_stock_with_units() -> None:
    """A custom train takes all five values, units allowed."""
    config = StockConfig.model_validate({
        "name": "custom", "length_m": "400 ft", "max_accel_mps2": "1.5 mphps",
        "service_decel_mps2": "2 mphps", "emergency_decel_mps2": "3 mphps",
        "mass_kg": "120 t"})
    stock = stock_from_config(config)
    assert stock == RollingStock("custom", 121.92, 0.67056, 0.89408, 1.34112, 120_000.0)


def test_library_overrides_of_any_value() -> None:
    """A library train takes overrides; a new length re-derives the mass."""
    config = StockConfig.model_validate({"name": "lrv", "length_m": 2 * 243.84,
                                         "max_accel_mps2": 1.0})
    assert config.max_accel_mps2 == 1.0
    assert math.isclose(config.mass_kg or 0.0, 2 * lrv().mass_kg)


def test_fixed_block_route_options_reach_the_plan(tmp_path: Path) -> None:
    """``route_setting_s`` (with units) and ``release`` reach the scheme plan; their defaults,
    0 s and "sectional", are in the resolved study (metadata.json) and left out of the plan's
    repr, so the run keys of studies without them stay what they were."""
    from capacity.braking.ieee1698 import Ieee1698Parameters
    from capacity.run.plans import scheme_plan

    text = ONE_SCHEME + '[[schemes]]\ntype = "fixed-block"\nlabel = "relay"\n' \
        'route_setting_s = "0.25 min"\nrelease = "route"\n'
    default, relay = load_study(write(tmp_path, text)).schemes
    assert isinstance(default, FixedBlockConfig) and isinstance(relay, FixedBlockConfig)
    assert default.model_dump()["route_setting_s"] == 0.0
    assert default.model_dump()["release"] == "sectional"
    plans = [scheme_plan(c, Ieee1698Parameters(), 22.352) for c in (default, relay)]
    assert (plans[1].route_setting_s, plans[1].release) == (15.0, "route")
    assert "route_setting_s" not in repr(plans[0]) and "release" not in repr(plans[0])
    assert "route_setting_s=15.0" in repr(plans[1]) and "release='route'" in repr(plans[1])
