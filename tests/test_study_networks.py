"""Study files on generated lines with sections and on user networks, run for real."""

from __future__ import annotations

from pathlib import Path

import pytest

from capacity.run.results import load_table
from capacity_cli import main

pytestmark = pytest.mark.integration

NETWORKS = Path(__file__).resolve().parent.parent / "networks"
SCHEMES = """[[schemes]]
type = "moving-block-worst-case"
[sweep]
coarse_headways_s = [60, 120, 240]
resolution_s = 20
[simulation]
jobs = 2
"""


def run(tmp_path: Path, text: str) -> tuple[int, Path]:
    study = tmp_path / "study.toml"
    study.write_text(text)
    out = tmp_path / "out"
    return main(["run", str(study), "--out", str(out)]), out


def test_generated_line_keeps_each_station_dwell(tmp_path: Path) -> None:
    """Stations at given chainages with their own dwells, a speed limit, a grade and a curve."""
    code, out = run(tmp_path, """name = "sections"
[network]
station_positions_m = ["0 m", "1.5 km", "3200 m"]
mas_mps = "80 km/h"
speed_limits = [[600, 1000, "40 km/h"]]
gradients = [[1800, 2600, 2.0]]
curves = [[2000, 2500, 600]]
station_dwell_s = [0, 45, 20]
exit_track_m = 1500
[timetable]
trains_per_direction = 2
dwell_s = 20
""" + SCHEMES)
    assert code == 0
    passages = load_table(out, "passages")
    lone = passages[(passages["purpose"] == "unimpeded") & (passages["direction"] == "up")]
    dwell_s = (lone["depart_s"] - lone["arrive_s"]).dropna().tolist()
    assert dwell_s == [45.0, 20.0]


def test_user_network_runs_as_it_is(tmp_path: Path) -> None:
    """The example user line (its own net, stops, dwells and MAS) runs under moving block."""
    code, out = run(tmp_path, f"""name = "user"
[network]
name = "user"
folder = "{NETWORKS / 'example_user_line'}"
[timetable]
trains_per_direction = 2
""" + SCHEMES)
    assert code == 0
    summary = load_table(out, "summary")
    assert summary["status"].eq("ok").all() and (summary["tph"] > 0).all()


def test_fixed_block_on_a_user_network_without_signals_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Fixed block needs the user network's own rail signals: exit 2 naming the scheme."""
    study = tmp_path / "study.toml"
    study.write_text(f"""[network]
name = "user"
folder = "{NETWORKS / 'example_user_line'}"
[[schemes]]
type = "fixed-block"
""")
    assert main(["validate", str(study)]) == 2
    assert "schemes[0]" in capsys.readouterr().err


def test_a_train_mix_runs_each_train_as_its_own_stock(tmp_path: Path) -> None:
    """mix = LRV, EMU: trains alternate; each keeps its own length, braking and run time."""
    code, out = run(tmp_path, """name = "mix"
[network]
n_stations = 3
station_spacing_m = 1500
[stocks.short_emu]
name = "emu"
length_m = 60
[timetable]
trains_per_direction = 4
directions = ["up"]
mix = ["rolling_stock", "short_emu"]
""" + SCHEMES)
    assert code == 0
    times = load_table(out, "run_times")
    search = times[times["purpose"] == "search"]
    assert set(search["stock"]) == {"lrv", "short_emu"}  # the mix's names for its trains
    by_train = search.groupby("train")["stock"].first()
    assert by_train["up_000"] == "lrv" and by_train["up_001"] == "short_emu"
    lone = times[times["purpose"] == "unimpeded"].set_index("stock")["run_time_s"]
    assert set(lone.index) == {"lrv", "short_emu"}  # a lone train of each type: its reference
    assert lone["short_emu"] < lone["lrv"]  # the EMU accelerates and brakes harder


def test_each_train_of_a_mix_has_its_own_on_board_sbd() -> None:
    """[stocks.x] sbd overrides the study's [sbd] for that train's worst-case supervision
    (here also its own braking and acceleration, pinned to the LRV's so that only the reaction
    time differs)."""
    from capacity.run.onboard_models import make_authorities
    from capacity.run.plans import run_spec
    from capacity.run.sweep import plans_of
    from capacity.study.schema import Study

    study = Study.model_validate({
        "stocks": {"quick": {"name": "emu", "sbd": {
            "reaction_time_s": 2.0, "brake_rate_mps2": 0.3933952, "runaway_accel_mps2": 0.89408}}},
        "timetable": {"mix": ["rolling_stock", "quick"]},
        "schemes": [{"type": "moving-block-worst-case"}],
    })
    spec = run_spec(study, plans_of(study)[0], 120.0)
    assert [p.reaction_time_s for p in spec.mix_sbds] == [8.0, 2.0]
    lrv, emu = make_authorities(spec)
    # SBD(0) shrinks by the 6 s of reaction at the 3 mph overspeed
    assert lrv.min_standstill_gap_m() - emu.min_standstill_gap_m() == pytest.approx(
        6.0 * 3 * 0.44704, rel=1e-6)


def test_a_given_timetable_is_evaluated_as_it_stands(tmp_path: Path) -> None:
    """Departures instead of a headway: one run of them, judged train by train, occupancy."""
    code, out = run(tmp_path, """name = "given"
[network]
n_stations = 3
station_spacing_m = 1500
[timetable]
directions = ["up"]
departures = [
  { time_s = 0, direction = "up" },
  { time_s = 60, direction = "up", train = "emu" },
  { time_s = "5 min", direction = "up" },
]
""" + SCHEMES)
    assert code == 0
    summary = load_table(out, "summary")
    assert summary["status"].str.startswith("timetable").all()
    runs = load_table(out, "runs")
    assert sorted(runs["purpose"]) == ["timetable", "unimpeded", "unimpeded"]
    times = load_table(out, "run_times")
    given = times[times["purpose"] == "timetable"].sort_values("scheduled_depart_s")
    assert given["scheduled_depart_s"].tolist() == [0.0, 60.0, 300.0]
    assert given["stock"].tolist() == ["lrv", "emu", "lrv"]
    assert summary["occupancy_pct"].notna().all()
