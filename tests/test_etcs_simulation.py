"""ETCS supervision of simulated trains (traci_control.etcs_supervisor) on real libsumo lines:
the driver follows P, the on-board never needs to intervene, no MA is passed
(Friman 2006 in the simulation)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import pytest
from fixed_authority import FixedAuthority

from capacity.run.plans import run_spec
from capacity.run.spec import RunSpec
from capacity.run.sweep import plans_of
from capacity.study.schema import Study
from capacity_cli import main
from traci_control.simulation import Simulation, run, sumo_session

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
ETCS = {"emergency": {"delay_s": 2.0, "decel": [{"to_kmh": 100, "mps2": 1.2},
                                                 {"to_kmh": 600, "mps2": 1.0}]},
        "service": {"delay_s": 3.0, "decel": [{"to_kmh": 100, "mps2": 0.7},
                                               {"to_kmh": 600, "mps2": 0.6}]}}


def etcs_study(trains: int = 2, **stock: Any) -> Study:
    """8 km at 160 km/h, a 100 km/h restriction and a descent, two stations, ETCS EMUs."""
    return Study.model_validate({
        "network": {"station_positions_m": [0.0, 8000.0], "mas_mps": "160 km/h",
                    "speed_limits": [[3000.0, 4000.0, "100 km/h"]],
                    "gradients": [[1000.0, 3000.0, -1.5], [5000.0, 7000.0, 1.0]],
                    "exit_track_m": 3000.0},
        "rolling_stock": {"name": "emu", "length_m": 200.0, "service_decel_mps2": 0.7,
                          "emergency_decel_mps2": 1.2, "supervision": "etcs", "etcs": ETCS,
                          **stock},
        "timetable": {"trains_per_direction": trains, "directions": ["up"], "dwell_s": 30.0,
                      "stop_at_stations": True},
        "schemes": [{"type": "fixed-block", "aspects": 4, "block_length_m": 1000.0},
                    {"type": "moving-block-etcs"}],
    })


def spec_for(study: Study, kind: str, headway_s: float, trains: int | None = None) -> RunSpec:
    plan = next(p for p in plans_of(study) if p.kind == kind)
    return dataclasses.replace(run_spec(study, plan, headway_s, trains), record_trajectories=True)


@pytest.mark.parametrize("kind", ["fixed-block", "moving-block-etcs"])
def test_close_etcs_trains_never_need_an_intervention(kind: str) -> None:
    """A follower 60 s behind brakes for its end of authority on the P curve: no SBI or EBI
    intervention, no MA passed, both trains make their stops."""
    records = run(spec_for(etcs_study(), kind, 60.0))
    assert records.interventions == {"etcs_sbi_interventions": 0, "etcs_ebi_interventions": 0}
    assert records.overruns == 0 and records.min_margin_m > 0.0
    assert len(records.approaches) > 0
    assert {r.train for r in records.run_times} == {"up_000", "up_001"}
    sup = records.supervision_frame()
    assert (sup["speed_mps"] <= sup["sbi_mps"] + 1e-6).all()
    assert (sup["p_mps"] <= sup["w_mps"] + 1e-9).all() and (sup["w_mps"] <= sup["sbi_mps"]
                                                            + 1e-9).all()


def test_the_restriction_and_the_descent_are_supervised() -> None:
    """In the 100 km/h section the train runs at most 100 km/h; before it P is below 160."""
    records = run(spec_for(etcs_study(), "fixed-block", 600.0, trains=1))
    traj, sup = records.trajectory_frame(), records.supervision_frame()
    start = traj["front_m"].min()
    inside = traj[(traj["front_m"] > start + 3000.0) & (traj["front_m"] < start + 4000.0)]
    assert inside["speed_mps"].max() <= 100.0 / 3.6 + 1e-6
    before = sup[(sup["front_m"] > start + 2500.0) & (sup["front_m"] < start + 2990.0)]
    assert before["p_mps"].min() < 150.0 / 3.6


def test_train_halts_short_of_a_fixed_end_of_authority() -> None:
    """Toward an end of authority 3 km ahead the train stops a few metres short, never past."""
    spec = spec_for(etcs_study(), "fixed-block", 600.0, trains=1)
    with sumo_session(spec) as tracks:
        ma_m = tracks["up"].stations[0].stop_pos_m + 3000.0
        sim = Simulation(spec, tracks, {"up": FixedAuthority(ma_m)})
        fronts = []
        for _ in range(400):
            sim.step()
            fronts.append(sim.controller.train("up_000").front_m)
        etcs = sim.systems.etcs
        assert etcs is not None and etcs.sbi_interventions == etcs.ebi_interventions == 0
    assert max(fronts) < ma_m
    assert 0.0 < ma_m - fronts[-1] < 10.0
    assert fronts[-1] == pytest.approx(fronts[-30], abs=1e-6)  # standing


@pytest.mark.parametrize(("change", "message"), [
    ({"etcs": None}, "go together"),
    ({"supervision": "sbd"}, "go together"),
    ({"service_decel_mps2": 0.6, "emergency_decel_mps2": 0.65},
     "exceeds the train's emergency_decel_mps2"),
    ({"etcs": {**ETCS, "service": {"delay_s": 3.0, "decel": [{"to_kmh": 600, "mps2": 2.56}]}}},
     "2.55"),
])
def test_bad_etcs_stock_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         change: dict[str, Any], message: str) -> None:
    raw = tomllib.loads((ROOT / "studies" / "etcs_mainline.toml").read_text())
    stock = {**raw["rolling_stock"], **change}
    raw["rolling_stock"] = {k: v for k, v in stock.items() if v is not None}
    path = tmp_path / "bad.toml"
    path.write_text(_toml(raw))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and message in err and "Traceback" not in err


def test_moving_block_etcs_needs_etcs_trains(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    raw = tomllib.loads((ROOT / "studies" / "etcs_mainline.toml").read_text())
    raw["rolling_stock"] = {k: v for k, v in raw["rolling_stock"].items()
                            if k not in ("supervision", "etcs")}
    path = tmp_path / "bad.toml"
    path.write_text(_toml(raw))
    assert main(["validate", str(path)]) == 2
    assert "moving-block-etcs" in capsys.readouterr().err


def _toml(value: dict[str, Any], prefix: str = "") -> str:
    """A small TOML writer for the tests (tables, arrays of tables, scalars, inline lists)."""
    def scalar(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(scalar(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {scalar(x)}" for k, x in v.items()) + "}"
        return repr(v)
    lines = [f"{k} = {scalar(v)}" for k, v in value.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v
                                                 and isinstance(v[0], dict))]
    for k, v in value.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            lines += [f"[{name}]", _toml(v, name + ".")]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += [f"[[{name}]]", _toml(item, name + ".")]
    return "\n".join(lines)
