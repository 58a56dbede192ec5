"""Values ``validate`` accepted but ``run`` could not take (issue 14): each refused by
``validate`` with one line naming the key the user wrote, exit 2; and an output folder that
cannot be written is one line, exit 1, before any simulation."""

from __future__ import annotations

from pathlib import Path

import pytest

from capacity_cli import main

STUDY = """name = {name}
[network]
n_stations = 3
station_spacing_m = 1500.0
[timetable]
trains_per_direction = {trains}
directions = ["up"]
[[schemes]]
type = "moving-block-worst-case"
label = {label}
[simulation]
step_length_s = {step}
seed = {seed}
[outputs]
chart = {chart}
"""
GOOD = {"name": '"bounds"', "trains": "2", "label": '"mb"', "step": "1.0", "seed": "7",
        "chart": '"headway.png"'}


def _study(tmp_path: Path, **changes: str) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(**(GOOD | changes)), encoding="utf-8")
    return path


@pytest.mark.parametrize(("change", "key"), [
    ({"step": "1e-9"}, "simulation.step_length_s"),
    ({"seed": str(2**64)}, "simulation.seed"),
    ({"seed": "true"}, "simulation.seed"),
    ({"trains": "1000000"}, "timetable.trains_per_direction"),
    ({"chart": '"headway.exe"'}, "outputs.chart"),
    ({"chart": '""'}, "outputs.chart"),
    ({"chart": '"../../X.png"'}, "outputs.chart"),
    ({"chart": '"/tmp/X.png"'}, "outputs.chart"),
    ({"label": '"../../escape_label"'}, "schemes[0].label"),
    ({"label": '"a/b"'}, "schemes[0].label"),
    ({"name": '"../../X"'}, "name"),
    ({"name": '".hidden"'}, "name"),
    ({"name": '"' + "x" * 100_000 + '"'}, "name"),
])
def test_validate_refuses_what_run_could_not_take(
        tmp_path: Path, change: dict[str, str], key: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(_study(tmp_path, **change))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f": {key}:" in err and "Traceback" not in err


def test_the_good_study_validates(tmp_path: Path) -> None:
    assert main(["validate", str(_study(tmp_path))]) == 0


def test_an_output_folder_that_cannot_be_made_is_one_line_before_simulating(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--out`` under a file that is no folder, and under /proc: exit 2 / 1, one line,
    nothing simulated (no runs folder anywhere)."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder", encoding="utf-8")
    assert main(["run", str(_study(tmp_path)), "--out", str(blocker / "out")]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert main(["run", str(_study(tmp_path)), "--out", "/proc/capacity-test/out"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("capacity: error: /proc/capacity-test") and len(err) == 1
