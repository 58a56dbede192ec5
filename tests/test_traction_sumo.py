"""Integration: a train in SUMO follows its tractive-effort curve (traci_control.traction_limit).

The controller caps every command at v + a(v, G) dt; SUMO's Krauss vType moves the train by
it.  The speed SUMO reports after N seconds is compared with the curve integrated here in
plain Python (explicit Euler at the run's step, the mean grade under the train from the track
database), from the step the train first moves.
"""

from __future__ import annotations

from typing import Any

import pytest

from capacity.model.stock import RollingStock
from capacity.model.track import TrackDatabase
from capacity.run.plans import run_spec
from capacity.run.sweep import plans_of
from capacity.study.schema import Study
from traci_control.simulation import Simulation, sumo_session

pytestmark = pytest.mark.integration

RUN_S = 40  # the LRV reaches the 50 mph MAS after about 36 s on level track
COMPARE_S = 30  # when the grades are compared: the LRV is below the MAS on level and up-grade
# The Euler step is the same on both sides: measured 0.0 m/s apart at every step (SUMO 1.28);
# 1 mm/s leaves room for float rounding in another SUMO build.
SPEED_TOL_MPS = 1e-3


def _study(stock: dict[str, Any], gradients: list[list[float]]) -> Study:
    """One LRV-like train running through a 5 km line, no stops, moving block (no MA ahead)."""
    return Study.model_validate({
        "network": {"n_stations": 2, "station_spacing_m": 5000.0, "exit_track_m": 1500.0,
                    "gradients": gradients},
        "rolling_stock": stock,
        "timetable": {"trains_per_direction": 1, "dwell_s": 20.0, "directions": ["up"],
                      "stop_at_stations": False},
        "schemes": [{"type": "moving-block-worst-case"}],
    })


def _sumo_speeds(study: Study) -> tuple[list[float], RollingStock, TrackDatabase]:
    """The train's speed (SUMO's, as the controller reads it) every step of 1 s from the
    first in which it moves, RUN_S of them."""
    spec = run_spec(study, plans_of(study)[0], 600.0, 1)
    assert spec.step_length_s == 1.0
    speeds: list[float] = []
    with sumo_session(spec) as tracks:
        sim = Simulation(spec, tracks)
        while len(speeds) < RUN_S:
            sim.step()
            if sim.controller.active:
                speed = sim.controller.train("up_000").speed_mps
                if speed > 0.0 or speeds:
                    speeds.append(speed)
        return speeds, spec.stock, tracks["up"]


def _integrated(stock: RollingStock, track: TrackDatabase, front_m: float, top_mps: float,
                steps: int) -> list[float]:
    """v_{n+1} = min(v_n + a(v_n, mean grade under the train) dt, top), x_{n+1} = x_n +
    v_{n+1} dt, dt = 1 s."""
    v, speeds = 0.0, []
    for _ in range(steps):
        grade_pct = track.average_grade_pct(front_m - stock.length_m, front_m)
        v = min(max(0.0, v + stock.accel_mps2(v, grade_pct)), top_mps)
        front_m += v
        speeds.append(v)
    return speeds


@pytest.mark.parametrize("grade_pct", [0.0, 2.0, -2.0])
def test_the_lrv_in_sumo_follows_its_curve(grade_pct: float) -> None:
    """Level, 2 % up and 2 % down from the first station: every step of the first 40 s,
    SUMO's speed is the curve integrated up to the MAS within 1 mm/s."""
    study = _study({"name": "lrv"}, [[0.0, 5000.0, grade_pct]])
    speeds, stock, track = _sumo_speeds(study)
    expected = _integrated(stock, track, track.stations[0].stop_pos_m, study.network.mas_mps,
                           len(speeds))
    assert speeds[COMPARE_S] == pytest.approx(expected[COMPARE_S], abs=SPEED_TOL_MPS)
    assert max(abs(a - b) for a, b in zip(speeds, expected, strict=True)) < SPEED_TOL_MPS
    # the curve, not the constant 2 mphps: the first second is 2 mphps, after 20 s at least
    # 5 % below what the constant would give (13 % on level track)
    assert speeds[0] == pytest.approx(stock.max_accel_mps2, abs=1e-9)
    assert speeds[19] < 0.95 * 20 * stock.max_accel_mps2


def test_an_up_grade_slows_the_train_in_sumo() -> None:
    """The same train after 30 s: 2 % up is slower than level, which is slower than 2 %
    down."""
    at_s = [_sumo_speeds(_study({"name": "lrv"}, [[0.0, 5000.0, g]]))[0][COMPARE_S]
            for g in (2.0, 0.0, -2.0)]
    assert at_s[0] < at_s[1] < at_s[2]


def test_a_custom_train_without_traction_keeps_its_constant_acceleration() -> None:
    """No traction data: the constant max_accel_mps2 (today's behaviour, warned of)."""
    stock = {"name": "custom", "length_m": 100.0, "max_accel_mps2": 0.5,
             "service_decel_mps2": 0.9, "emergency_decel_mps2": 1.3, "mass_kg": 180e3}
    speeds, _, _ = _sumo_speeds(_study(stock, []))
    assert speeds[:5] == pytest.approx([0.5, 1.0, 1.5, 2.0, 2.5], abs=1e-9)
