"""Each train's IEEE 1698 SBD from the train itself (capacity.study.sbd_sources): its guaranteed
(or emergency) braking rate and its acceleration, the study's and the train's overrides on top,
the LRV's §3.2 values (Thurston 2012) only where nothing else is given -- and said so."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Final

import pytest

from capacity.braking.ieee1698 import Ieee1698Parameters, sbd_distance_m
from capacity.core.units import mph_to_mps
from capacity.model.stock import BUILT_IN_STOCK, RollingStock
from capacity.output.sbd_parameters import sbd_parameters_frame, sbd_parameters_text
from capacity.run.plans import sbd_of, sbd_warnings
from capacity.run.sweep import plans_of
from capacity.study.load import load_study
from capacity.study.sbd_sources import LRV_DEFAULT, STUDY, TRAIN, train_sbd
from capacity_cli import main

#: The tram of issue 13: 1.2 m/s^2 service, 2.5 m/s^2 emergency braking (a custom train).
TRAM: Final = RollingStock("custom", 40.0, 1.3, 1.2, 2.5, 60_000.0)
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
{extra}
[[schemes]]
type = "fixed-block"
[[schemes]]
type = "moving-block-worst-case"
"""


def test_the_lrv_runs_on_its_own_values() -> None:
    """The dissertation's LRV: §3.2's parameters exactly, none borrowed, its braking rate
    its guaranteed 0.88 mphps and its runaway its 2 mphps maximum acceleration."""
    sbd = train_sbd(BUILT_IN_STOCK["lrv"]())
    assert sbd.parameters == Ieee1698Parameters()
    assert sbd.borrowed == () and not sbd.nominal_braking
    assert sbd.sources["brake_rate_mps2"] == "the train: guaranteed_decel_mps2"
    assert sbd.sources["runaway_accel_mps2"] == "the train: max_accel_mps2"


def test_a_tram_brakes_at_its_own_rate_and_borrows_the_rest() -> None:
    """The tram has no guaranteed rate: its SBD brakes at its 2.5 m/s^2 emergency rate (and
    says so) and runs away at its 1.3 m/s^2; the eight other parameters are the LRV's."""
    sbd = train_sbd(TRAM)
    assert sbd.parameters.brake_rate_mps2 == 2.5 and sbd.parameters.runaway_accel_mps2 == 1.3
    assert sbd.nominal_braking
    assert len(sbd.borrowed) == 8 and "reaction_time_s" in sbd.borrowed
    assert all(sbd.sources[k] == LRV_DEFAULT for k in sbd.borrowed)


def test_overrides_win_study_then_train() -> None:
    sbd = train_sbd(TRAM, {"brake_rate_mps2": 1.0, "reaction_time_s": 2.0},
                    {"brake_rate_mps2": 1.5})
    assert sbd.parameters.brake_rate_mps2 == 1.5 and sbd.sources["brake_rate_mps2"] == TRAIN
    assert sbd.parameters.reaction_time_s == 2.0 and sbd.sources["reaction_time_s"] == STUDY
    assert "reaction_time_s" not in sbd.borrowed


@pytest.mark.parametrize("speed_mph", [20.0, 50.0])
def test_a_stronger_guaranteed_rate_never_lengthens_the_sbd(speed_mph: float) -> None:
    v = mph_to_mps(speed_mph)
    rates = [0.3934, 0.9, 1.5, 2.5]
    sbds = [sbd_distance_m(v, train_sbd(RollingStock("custom", 40.0, 1.3, 0.3, 2.5, 6e4,
                                                      guaranteed_decel_mps2=r)).parameters)
            for r in rates]
    assert sbds == sorted(sbds, reverse=True) and sbds[0] > sbds[-1]


def _study(tmp_path: Path, extra: str = "") -> Path:
    path = tmp_path / "tram.toml"
    path.write_text(TRAM_STUDY.format(extra=extra), encoding="utf-8")
    return path


def test_the_tram_study_s_sbd_and_blocks_follow_its_braking(tmp_path: Path) -> None:
    """Issue 13's acceptance: changing the stock's braking changes the SBD and the fixed
    block length (derived from the SBD at the MAS); at 2.5 m/s^2 both are far below the
    869 m the LRV's 0.39 m/s^2 gave."""
    plain = load_study(_study(tmp_path))
    stronger = load_study(_study(tmp_path, "guaranteed_decel_mps2 = 2.0"))
    weaker = load_study(_study(tmp_path, "guaranteed_decel_mps2 = 1.0"))
    blocks = [plans_of(s)[0].block_length_m for s in (plain, stronger, weaker)]
    assert [sbd_of(s).brake_rate_mps2 for s in (plain, stronger, weaker)] == [2.5, 2.0, 1.0]
    assert blocks[0] < blocks[1] < blocks[2] < 869.0


def test_validate_warns_of_borrowed_values_and_a_nominal_rate(tmp_path: Path) -> None:
    """One line each on stderr, exit 0 (the third: the custom train has no traction data);
    with its own parameters and a guaranteed rate, none."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(["validate", str(_study(tmp_path))]) == 0
    lines = err.getvalue().splitlines()
    assert len(lines) == 3 and all(line.startswith("warning: ") for line in lines)
    assert "from the LRV of Thurston 2012" in lines[0] and "reaction_time_s" in lines[0]
    assert "nominal emergency rate (2.5 m/s²)" in lines[1]
    assert "no traction data" in lines[2] and "max_accel_mps2 (1.3 m/s²)" in lines[2]
    own = ("guaranteed_decel_mps2 = 2.0\n[sbd]\noverspeed_mps = 0.5\nreaction_time_s = 1.5\n"
           "runaway_time_s = 0.5\npropulsion_removal_s = 0.5\ndead_time_s = 0.3\n"
           "build_up_s = 0.5\nbuild_up_fraction = 0.5\noverhang_m = 2.0\n")
    assert sbd_warnings(load_study(_study(tmp_path, own))) == []


def test_an_sbd_longer_than_the_station_spacing_is_warned_of(tmp_path: Path) -> None:
    """The LRV's 0.39 m/s^2 over 1600 m stations at 70 km/h: 869 m is not, 90 km/h with
    0.2 m/s^2 guaranteed is (1.9 km)."""
    slow = _study(tmp_path, "guaranteed_decel_mps2 = 0.2").read_text(encoding="utf-8")
    path = tmp_path / "slow.toml"
    path.write_text(slow.replace('"70 km/h"', '"90 km/h"'), encoding="utf-8")
    assert any("longer than the station spacing (1600 m)" in w
               for w in sbd_warnings(load_study(path)))


def test_the_table_lists_every_parameter_with_its_source() -> None:
    frame = sbd_parameters_frame([train_sbd(TRAM), train_sbd(TRAM)])
    assert len(frame) == 10 and set(frame["source"]) >= {LRV_DEFAULT}
    row = frame.set_index("parameter").loc["brake_rate_mps2"]
    assert row["value"] == 2.5 and row["parts"] == "G, H+I"
    assert "custom: the train: max_accel_mps2: runaway_accel_mps2 1.3" in sbd_parameters_text(
        frame)
