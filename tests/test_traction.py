"""Tractive effort and running resistance (capacity.model.traction): golden numbers from the
specs, the curves' shapes, and the bound everything else relies on (never above the train's
maximum acceleration)."""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from capacity.core.units import (
    G_MPS2,
    MPS2_PER_MPHPS,
    lbf_to_n,
    mph_to_mps,
    mphps_to_mps2,
    mps2_to_mphps,
)
from capacity.model.stock import BUILT_IN_STOCK, FREIGHT_CONSISTS, LOCO_AXLES, resistance_lbf
from capacity.model.track import TrackDatabase
from capacity.model.traction import (
    PASSENGER_ROTATING_MASS_FACTOR,
    DavisResistance,
    DavisVehicle,
    Traction,
    TractiveEffort,
    effective_grade_pct,
    modified_davis,
)
from capacity.ptc.forces import davis_resistance_lbf
from capacity.study.stock import StockConfig, stock_from_config, traction_warning
from traci_control.traction_limit import TractionLimit

STOCKS = {name: factory() for name, factory in BUILT_IN_STOCK.items()}
speeds = st.floats(min_value=0.0, max_value=45.0, allow_nan=False)
grades = st.floats(min_value=-4.0, max_value=4.0, allow_nan=False)
names = st.sampled_from(sorted(STOCKS))


def test_modified_davis_is_pbea_f353_for_the_spec_s_train() -> None:
    """TTCI PBEA 2012 F3.5.3 for W = 10000 tons, 424 axles, 3 locomotives and 100 cars at
    50 mph: 6000 + 8480 + 5000 + (0.882 + 7) 2500 = 39185 lbf, to 1e-9 relative."""
    r = modified_davis([DavisVehicle(3, 208.0, 8, 0.294), DavisVehicle(100, 93.76, 4, 0.07)])
    expected_lbf = -davis_resistance_lbf(10000.0, 424, 3, 100, 50.0)
    assert expected_lbf == 39185.0
    assert r.force_n(mph_to_mps(50.0)) == pytest.approx(lbf_to_n(expected_lbf), rel=1e-9)


@pytest.mark.parametrize("name", sorted(FREIGHT_CONSISTS))
@pytest.mark.parametrize("v_mph", [0.0, 10.0, 30.0, 50.0, 70.0])
def test_freight_resistance_is_the_consist_s_f353(name: str, v_mph: float) -> None:
    """Each library freight train resists as F3.5.3 over its consist (the PTC's formula)."""
    consist = FREIGHT_CONSISTS[name]
    stock = STOCKS[name]
    assert stock.traction is not None
    n_axles = consist.n_cars * consist.axles_per_car + consist.n_locos * LOCO_AXLES
    spec_lbf = -davis_resistance_lbf(consist.train_tons, n_axles, consist.n_locos,
                                     consist.n_cars, v_mph)
    assert spec_lbf == pytest.approx(resistance_lbf(consist, v_mph), rel=1e-12)
    got_n = stock.traction.resistance.force_n(mph_to_mps(v_mph))
    assert got_n == pytest.approx(lbf_to_n(spec_lbf), rel=1e-9)


def test_rotating_mass_factor_is_thurston_appendix_b_s_956() -> None:
    """Thurston 2012 App. B: 95.6 lb per ton and mphps, against 2000 lb x 1 mphps / g."""
    mass_only_lbf = 2000.0 * MPS2_PER_MPHPS / G_MPS2  # 91.17 lb
    assert mass_only_lbf == pytest.approx(91.17, abs=0.01)
    factor = PASSENGER_ROTATING_MASS_FACTOR
    assert factor == pytest.approx(95.6 / mass_only_lbf, rel=1e-12)


def test_lrv_starts_at_the_dissertation_s_2_mphps() -> None:
    """From a stand on level track the LRV makes exactly 2 mphps (Thurston 2012 §3.2 D), its
    maximum acceleration; the power limit then takes it down, to 0.745 mphps at 50 mph."""
    lrv = STOCKS["lrv"]
    assert lrv.accel_mps2(0.0) == pytest.approx(mphps_to_mps2(2.0), abs=1e-12)
    assert lrv.max_accel_mps2 == pytest.approx(mphps_to_mps2(2.0), abs=1e-12)
    assert mps2_to_mphps(lrv.accel_mps2(mph_to_mps(50.0))) == pytest.approx(0.745, abs=1e-3)
    assert lrv.traction is not None
    assert lrv.traction.effort.base_speed_mps == pytest.approx(mph_to_mps(20.0), abs=0.1)


def test_a_percent_of_grade_is_thurston_s_02195_mphps() -> None:
    """Thurston 2012 App. B: each 1 % of grade takes 0.2195 mphps (0.22 G of eq. 1), here on
    a train without rotating mass (freight, PBEA F3.9); his g of 32.1933 ft/s^2 against
    standard gravity's 32.174 makes the last digit (0.2194)."""
    stock = STOCKS["manifest-freight"]
    drop = stock.accel_mps2(mph_to_mps(30.0), 0.0) - stock.accel_mps2(mph_to_mps(30.0), 1.0)
    assert mps2_to_mphps(drop) == pytest.approx(0.2195, abs=2e-4)


def test_curves_count_as_004_pct_of_grade_per_degree() -> None:
    """PBEA F3.5.2: F_CRV = 0.8 W Crv against F_GRD = 20 W %Grd."""
    assert effective_grade_pct(0.0, 1.0) == pytest.approx(0.04)


@given(name=names, v1=speeds, v2=speeds, grade=grades)
def test_acceleration_never_rises_with_speed(name: str, v1: float, v2: float,
                                             grade: float) -> None:
    """Above the base speed the power limit falls as 1/v and resistance grows; below it the
    effort is constant and resistance still grows: a(v) never rises with v."""
    stock = STOCKS[name]
    lo, hi = sorted((v1, v2))
    assert stock.accel_mps2(hi, grade) <= stock.accel_mps2(lo, grade) + 1e-12


@given(name=names, v=speeds)
def test_acceleration_falls_strictly_above_the_base_speed(name: str, v: float) -> None:
    """Past the base speed, 1 m/s faster is strictly less acceleration (level track)."""
    stock = STOCKS[name]
    assert stock.traction is not None
    v = stock.traction.effort.base_speed_mps + v
    assert stock.accel_mps2(v + 1.0) < stock.accel_mps2(v)


@given(name=names, v=speeds, g1=grades, g2=grades)
def test_a_steeper_up_grade_never_accelerates_more(name: str, v: float, g1: float,
                                                   g2: float) -> None:
    """The grade force only takes away as the grade rises."""
    stock = STOCKS[name]
    lo, hi = sorted((g1, g2))
    assert stock.accel_mps2(v, hi) <= stock.accel_mps2(v, lo) + 1e-12


@given(name=names, v=speeds, grade=st.floats(min_value=-10.0, max_value=10.0))
def test_never_above_the_maximum_acceleration(name: str, v: float, grade: float) -> None:
    """Down any grade the traction control keeps to max_accel_mps2 (Thurston 2012 App. B's
    comfort limit): the SBD's runaway acceleration and the interlocking's horizon, which take
    max_accel_mps2, stay upper bounds."""
    stock = STOCKS[name]
    assert stock.accel_mps2(v, grade) <= stock.max_accel_mps2


def test_without_traction_the_acceleration_is_the_constant() -> None:
    """A train without traction data accelerates at max_accel_mps2 whatever its speed."""
    stock = dataclasses.replace(STOCKS["emu"], traction=None)
    assert stock.accel_mps2(30.0, 3.0) == stock.accel_mps2(0.0) == stock.max_accel_mps2
    assert "traction" not in repr(stock)  # run keys of such trains stay what they were


@pytest.mark.parametrize("bad", [
    {"a_n": -1.0, "b_n_per_mps": 0.0, "c_n_per_mps_sq": 0.0},
    {"a_n": 0.0, "b_n_per_mps": math.nan, "c_n_per_mps_sq": 0.0},
])
def test_davis_coefficients_are_checked(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="must be >= 0"):
        DavisResistance(**bad)


def test_effort_and_factor_are_checked() -> None:
    with pytest.raises(ValueError, match="power_w"):
        TractiveEffort(starting_n=1e5, power_w=0.0)
    with pytest.raises(ValueError, match="rotating_mass_factor"):
        Traction(TractiveEffort(1e5, 1e6), DavisResistance(0.0, 0.0, 0.0), 0.9)


def _track(grades_pct: tuple[float, ...], starts_m: tuple[float, ...]) -> TrackDatabase:
    return TrackDatabase(direction="up", edges=("a",), edge_start_m=(0.0,), length_m=5000.0,
                         speed_starts_m=(0.0,), speed_limits_mps=(25.0,),
                         grade_starts_m=starts_m, grades_pct=grades_pct, stations=())


def test_the_limit_uses_the_mean_grade_under_the_train() -> None:
    """PBEA F3.4.1: a train half on a 2 % up-grade feels 1 %; the cap is v + a(v, 1 %) dt."""
    lrv = STOCKS["lrv"]
    limit = TractionLimit({"up": _track((0.0, 2.0), (0.0, 1000.0))}, (lrv,), 1.0)
    front_m = 1000.0 + lrv.length_m / 2.0
    assert limit.grade_pct("up", front_m - lrv.length_m, front_m) == pytest.approx(1.0)
    expected = 10.0 + lrv.accel_mps2(10.0, 1.0)
    assert limit.speed_mps(0, "up", front_m - lrv.length_m, front_m, 10.0) == (
        pytest.approx(expected, abs=1e-12))


def test_the_limit_never_backs_a_train_that_cannot_start() -> None:
    """On a grade it cannot climb a standing train stays standing (speed 0, not negative)."""
    freight = STOCKS["unit-freight"]
    limit = TractionLimit({"up": _track((3.0,), (0.0,))}, (freight,), 1.0)
    assert freight.accel_mps2(0.0, 3.0) < 0.0
    assert limit.speed_mps(0, "up", 100.0, 100.0 + freight.length_m, 0.0) == 0.0


def test_library_traction_overrides_and_derived_start() -> None:
    """Less power means less acceleration at speed, not from a stand; a heavier passenger
    train keeps its maximum acceleration (its starting effort follows, k m a + R(0))."""
    base = stock_from_config(StockConfig(name="lrv"))
    weak = stock_from_config(StockConfig.model_validate({"name": "lrv", "max_power_w": "2 MW"}))
    heavy = stock_from_config(StockConfig.model_validate({"name": "lrv", "mass_kg": "700 t"}))
    assert weak.accel_mps2(0.0) == pytest.approx(base.accel_mps2(0.0))
    assert weak.accel_mps2(20.0) < base.accel_mps2(20.0)
    assert heavy.accel_mps2(0.0) == pytest.approx(base.max_accel_mps2)
    assert heavy.accel_mps2(20.0) < base.accel_mps2(20.0)


def test_custom_traction_all_or_none() -> None:
    """A custom train gives every traction key but the starting effort, or none (then it is
    warned of); some of them is an error naming the missing ones."""
    five = {"name": "custom", "length_m": 100.0, "max_accel_mps2": 1.0,
            "service_decel_mps2": 0.9, "emergency_decel_mps2": 1.3, "mass_kg": "180 t"}
    plain = stock_from_config(StockConfig.model_validate(five))
    assert plain.traction is None
    assert "no traction data" in (traction_warning("custom", plain) or "")
    assert traction_warning("lrv", STOCKS["lrv"]) is None
    with pytest.raises(ValueError, match="missing davis_a_n"):
        StockConfig.model_validate({**five, "max_power_w": "2 MW"})
    full = StockConfig.model_validate({
        **five, "max_power_w": "2 MW", "davis_a_n": "2 kN", "davis_b_n_per_mps": 20.0,
        "davis_c_n_per_mps_sq": 11.0, "rotating_mass_factor": 1.08})
    stock = stock_from_config(full)
    assert stock.traction is not None and stock.traction.effort.power_w == 2e6
    assert stock.accel_mps2(0.0) == pytest.approx(1.0)  # the start follows max_accel_mps2
    assert full.starting_tractive_effort_n == pytest.approx(1.08 * 180e3 + 2e3)


def test_the_controller_caps_its_commands_at_the_curve() -> None:
    """Through the kinematic stand-in for SUMO (accel cap far above the train's): a lone LRV
    on a 1 % up-grade, no MA ahead, speeds up by exactly a(v, G) dt each step."""
    from capacity.braking.onboard import ServiceBrakingModel
    from capacity.model.track import Station
    from tests.kinematic_port import KinematicPort
    from traci_control.controller import Controller, ControlRules, TrainTypes
    from traci_control.schemes import MovingBlock
    from traci_control.supervision import ModelSupervision

    lrv = STOCKS["lrv"]
    station = Station("s1", "first", 300.0, 50.0)
    track = dataclasses.replace(_track((1.0,), (0.0,)), speed_limits_mps=(40.0,),
                                stations=(station, Station("s2", "last", 4900.0, 4700.0)))
    port = KinematicPort(accel_mps2=5.0, decel_mps2=5.0, dt_s=1.0)
    model = ServiceBrakingModel(lrv.service_decel_mps2, 1.0)
    controller = Controller({"up": track}, {"up": MovingBlock(0.0)},
                            ModelSupervision([model], (lrv.emergency_decel_mps2,)),
                            ControlRules(1.0, 0.0, False, 0.05),
                            TrainTypes((lrv.service_decel_mps2,), (lrv.emergency_decel_mps2,),
                                       (lrv,)), port=port)
    port.add("t")
    controller.admit("t", "up", 0.0, 300.0, lrv.length_m)
    speeds = []
    for k in range(30):
        controller.step(float(k))
        speeds.append(port.speeds_mps["t"])
        port.step()
    moving = [v for v in speeds if v > 0.0]
    assert moving[0] == pytest.approx(lrv.accel_mps2(0.0, 1.0), abs=1e-12)
    assert len(moving) > 20
    for v0, v1 in itertools.pairwise(moving):
        assert v1 == pytest.approx(v0 + lrv.accel_mps2(v0, 1.0), abs=1e-12)
        assert v1 - v0 < lrv.accel_mps2(v0, 0.0)  # the up-grade takes its share
