"""Study files: the quickstart validates; each user mistake is one StudyError naming file, field."""

from __future__ import annotations

from pathlib import Path

import pytest

from capacity.errors import StudyError
from capacity.study import (
    QUICKSTART,
    FixedBlockConfig,
    MovingBlockAdhesionConfig,
    MovingBlockConfig,
    MovingBlockStatisticalConfig,
    Study,
    load_study,
    scheme_label,
)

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
    # the line and train of its comments (001 Appendix C, §3.2)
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
        pytest.param('name = "no schemes"\n', "schemes", ["required"], id="no schemes"),
        pytest.param('[timetable]\nheadway_s = "3 min"\n' + ONE_SCHEME,
                     "timetable.headway_s", ["number"], id="text for a number"),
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
