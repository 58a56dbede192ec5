"""Platform lengths: the generated line's ``[network] platform_length_m``, a user network's
trainStops, and the warning for a train longer than a platform it stops at."""

from __future__ import annotations

from pathlib import Path

import pytest

from capacity.run.plans import network_for
from capacity.run.sweep import plans_of
from capacity.study.load import load_study
from capacity_cli import main
from networks.trackdb import track_database

NETS = Path(__file__).resolve().parent / "data" / "nets"
TRAM = """name = "tram"
[network]
n_stations = 4
station_spacing_m = 200.0
mas_mps = "50 km/h"
{platform}
[rolling_stock]
name = "custom"
length_m = 40.0
max_accel_mps2 = 1.2
service_decel_mps2 = 1.2
emergency_decel_mps2 = 2.5
mass_kg = 40000.0
[timetable]
directions = ["up"]
[[schemes]]
type = "moving-block-worst-case"
"""


@pytest.mark.integration
def test_a_tram_line_with_short_platforms_builds_them(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """200 m between stations leaves no room for the default 250 m platforms (exit 2, the
    network named); 60 m platforms fit, and the trainStops are 60 m long."""
    path = tmp_path / "tram.toml"
    path.write_text(TRAM.format(platform=""), encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    assert "a platform must fit on the entry track and between stations" in capsys.readouterr().err
    path.write_text(TRAM.format(platform="platform_length_m = 60.0"), encoding="utf-8")
    assert main(["validate", str(path)]) == 0
    study = load_study(path)
    db = track_database(network_for(study, plans_of(study)[0]), "up")
    assert [s.platform_length_m for s in db.stations] == pytest.approx([60.0] * 4, abs=0.01)


def test_a_train_longer_than_the_trainstops_is_warned_of(
        capsys: pytest.CaptureFixture[str]) -> None:
    """Jena's OSM trainStops are 25 m long, its study's tram 40 m: validate passes and warns,
    per direction, naming the platforms."""
    assert main(["validate", str(NETS / "jena_tram" / "study.toml")]) == 0
    err = capsys.readouterr().err
    assert ("train 'emu' (40 m) is longer than 2 platform(s) on up: Freizeitbad 25 m, "
            "Winzerla 25 m") in err
    assert "longer than 2 platform(s) on down" in err
