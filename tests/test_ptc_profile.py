"""Penalty and emergency braking profiles, TTCI PBEA v3.3 F3.9 and F3.11.

The golden check is a hand integration of the same F3.5/F3.9 equations, written out with the
spec's numbers, for a small train whose brake cylinder pressure is held constant (a settled
emergency application, BPP already 0 psi); it agrees to float rounding (rel=1e-9).  The other
tests are physics orderings and invariants.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from capacity.ptc import airbrake
from capacity.ptc.airbrake import AirBrakeParams, AirBrakeState, BrakeSystemState
from capacity.ptc.consist import Consist, Locomotive, LocomotiveStatus, TrainType
from capacity.ptc.profile import (
    BrakingProfile,
    ProfilePoint,
    advance,
    emergency_profile,
    penalty_profile,
)
from capacity.ptc.track import PiecewiseProfile

FLAT = PiecewiseProfile(((0.0, 0.0),))
REL = 1e-9


def small(brake_shoe_force_lbf: float | None = None) -> Consist:
    """One 200-ton 6-axle locomotive and 10 loaded manifest cars of 100 t / 4 axles."""
    loco = Locomotive(1, 200.0, LocomotiveStatus.RUN, 73.0, 6)
    return Consist(TrainType.MANIFEST, (loco,), trailing_weight_tons=1000.0, trailing_axles=40,
                   length_ft=673.0, loaded_cars=10, empty_cars=0,
                   brake_shoe_force_lbf=brake_shoe_force_lbf)


def manifest() -> Consist:
    """One locomotive, 50 loaded and 30 empty manifest cars, 6000 t trailing, 5073 ft."""
    loco = Locomotive(1, 200.0, LocomotiveStatus.RUN, 73.0, 6)
    return Consist(TrainType.MANIFEST, (loco,), 6000.0, 320, 5073.0, 50, 30)


def air_of(c: Consist) -> AirBrakeParams:
    """F3.3 default timings from the consist's T_APPLY."""
    return AirBrakeParams.from_t_apply(c.t_apply, c.n_cars)


def held_emergency(air: AirBrakeParams) -> AirBrakeState:
    """A settled emergency application: BPP vented to 0 psi, BCP at its equalized value."""
    s = AirBrakeState.charged(90.0)
    for _ in range(200):
        s = airbrake.step(s, 0.0, None, 1.0, air)
    assert s.state is BrakeSystemState.HOLDING_EMERGENCY
    return s


def grade(pct: float) -> PiecewiseProfile:
    """Constant grade of ``pct`` percent, rising with the location."""
    return PiecewiseProfile(((0.0, 0.0), (1000.0, 10.0 * pct)))


def hand_stop_ft(v_mph: float, bcp_psi: float, dt_s: float) -> float:
    """F3.9 by hand for ``small()`` on level tangent track, constant BCP (US units)."""
    w_tons, n_axles, n_locs, n_cars = 1200.0, 46, 1, 10
    f_b_nom = 40 * 5870.0  # Table F1: 40 axles * 5870 lbf (all loaded); 10 cars: no loco term
    shoe = f_b_nom * bcp_psi / 64.0 * (1.14 - 8.97 / bcp_psi)  # F3.3.5
    m_slug = w_tons * 2000.0 / (9.80665 / 0.3048)  # F3.9: m = W / g
    x, v = 0.0, v_mph * 5280.0 / 3600.0
    while True:
        v_mph = v * 3600.0 / 5280.0
        f_res = -(0.6 * w_tons + 20 * n_axles + 0.01 * w_tons * v_mph
                  + (0.294 * n_locs + 0.07 * n_cars) * v_mph**2)  # F3.5.3
        f_brk = -shoe * (0.255 + 0.11 * math.exp(-0.07 * v_mph))  # F3.5.4
        a = (f_res + f_brk) / m_slug
        if v + a * dt_s <= 0.0:
            return x + v * (v / -a) / 2.0  # the last step cut where v = 0
        x, v = x + v * dt_s + a / 2.0 * dt_s**2, v + a * dt_s


# --- golden: hand integration --------------------------------------------------------------


@pytest.mark.parametrize("dt_s", [1.0, 0.5])
def test_level_stop_matches_hand_integration(dt_s: float) -> None:
    """On level track with constant BCP the profile is the hand-integrated F3.9 loop."""
    c = small()
    air = air_of(c)
    brake = held_emergency(air)
    prof = penalty_profile(c, FLAT, 0.0, 30.0, brake, air, dt_s=dt_s)
    assert {p.bcp_psi for p in prof.points} == {brake.bcp_psi}
    assert prof.stop_ft == pytest.approx(hand_stop_ft(30.0, brake.bcp_psi, dt_s), rel=REL)


def test_time_step_changes_the_stop_little() -> None:
    """Halving dt moves the constant-BCP stop by under 1 % (integration error O(dt))."""
    c = small()
    air = air_of(c)
    brake = held_emergency(air)
    coarse = penalty_profile(c, FLAT, 0.0, 40.0, brake, air, dt_s=1.0).stop_ft
    fine = penalty_profile(c, FLAT, 0.0, 40.0, brake, air, dt_s=0.25).stop_ft
    assert coarse == pytest.approx(fine, rel=0.01)


def test_realistic_penalty_stop_distance() -> None:
    """A 6000 t manifest penalty stop from 50 mph on level track is about 0.9 mile."""
    c = manifest()
    prof = penalty_profile(c, FLAT, 0.0, 50.0, AirBrakeState.charged(90.0), air_of(c))
    assert prof.stopped
    assert 3000.0 < prof.stop_ft < 7000.0


# --- physics orderings -----------------------------------------------------------------------


def test_steeper_downgrade_stops_longer() -> None:
    """Level, -0.5 % and -1 %: each steeper downgrade lengthens the penalty stop."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    stops = [penalty_profile(c, grade(g), 0.0, 40.0, brake, air).stop_ft
             for g in (0.5, 0.0, -0.5, -1.0)]
    assert all(math.isfinite(s) for s in stops)
    assert stops == sorted(stops)
    assert len(set(stops)) == len(stops)


def test_heavier_brake_force_stops_shorter() -> None:
    """A larger nominal brake shoe force F_B,NOM shortens the stop."""
    brake = AirBrakeState.charged(90.0)
    light, heavy = small(150000.0), small(300000.0)
    d_light = penalty_profile(light, FLAT, 0.0, 40.0, brake, air_of(light)).stop_ft
    d_heavy = penalty_profile(heavy, FLAT, 0.0, 40.0, brake, air_of(heavy)).stop_ft
    assert d_heavy < d_light


def test_emergency_stops_shorter_than_penalty() -> None:
    """The 40 psi/s emergency profile stops short of the 4 psi/s penalty profile."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    pen = penalty_profile(c, FLAT, 0.0, 50.0, brake, air)
    emg = emergency_profile(c, FLAT, 0.0, 50.0, brake, air)
    assert emg.stop_ft < pen.stop_ft
    assert max(p.bcp_psi for p in emg.points) > max(p.bcp_psi for p in pen.points)


def test_emergency_shoe_factor_is_0_9() -> None:
    """With BCP held, emergency deceleration after the first step uses 0.9 F_B,SHOE (F3.11)."""
    c = small()
    air = air_of(c)
    brake = held_emergency(air)
    emg = emergency_profile(c, FLAT, 0.0, 30.0, brake, air)
    full = penalty_profile(c, FLAT, 0.0, 30.0, brake, air)
    scaled = small(c.f_b_nom * 0.9)
    nine_tenths = penalty_profile(scaled, FLAT, 0.0, 30.0, brake, air_of(scaled))
    assert full.stop_ft < emg.stop_ft < nine_tenths.stop_ft


def test_dynamic_brake_shortens_the_stop() -> None:
    """An active dynamic brake with DB_COEFF < 0 adds retarding force (F3.9 F_DB)."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    plain = penalty_profile(c, FLAT, 0.0, 50.0, brake, air)
    db = penalty_profile(c, FLAT, 0.0, 50.0, brake, air, db_coeff=-400000.0, db_active=True)
    off = penalty_profile(c, FLAT, 0.0, 50.0, brake, air, db_coeff=-400000.0, db_active=False)
    assert db.stop_ft < plain.stop_ft == off.stop_ft


def test_reverse_direction_mirrors_the_stop() -> None:
    """Running towards lower locations on level track stops the same distance away."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    fwd = penalty_profile(c, FLAT, 10000.0, 45.0, brake, air)
    rev = penalty_profile(c, FLAT, 10000.0, 45.0, brake, air, direction=-1)
    assert rev.stop_ft - 10000.0 == pytest.approx(10000.0 - fwd.stop_ft, rel=REL)
    assert rev.stop_distance_ft == pytest.approx(fwd.stop_distance_ft, rel=REL)


def test_grade_seen_from_the_running_direction() -> None:
    """Track rising with the location is uphill forwards and downhill in reverse."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    up = penalty_profile(c, grade(1.0), 10000.0, 40.0, brake, air)
    down = penalty_profile(c, grade(1.0), 10000.0, 40.0, brake, air, direction=-1)
    assert up.stop_distance_ft < down.stop_distance_ft
    assert up.equivalent_grade_pct == pytest.approx(1.0, rel=REL)
    assert down.equivalent_grade_pct == pytest.approx(-1.0, rel=REL)


# --- the profile object ------------------------------------------------------------------------


def test_stop_is_interpolated_inside_the_last_step() -> None:
    """The last point has v = 0 at a fraction of a step, where v_PREV^2 / -2a puts it."""
    c = small()
    air = air_of(c)
    prof = penalty_profile(c, FLAT, 0.0, 30.0, held_emergency(air), air)
    prev, last = prof.points[-2], prof.points[-1]
    assert last.v_mph == 0.0 and prof.stop_ft == last.x_ft
    assert 0.0 < last.t_s - prev.t_s <= 1.0
    assert prev.t_s == float(len(prof.points) - 2)
    assert prof.speed_at_mph(prof.stop_ft) == 0.0
    assert prof.speed_at_mph(prof.stop_ft + 100.0) == 0.0


def test_advance_cuts_the_step_at_zero_speed() -> None:
    """Constant deceleration: 22 ft/s at -11 ft/s^2 stops after 2 s and 22 ft (v^2 / 2a)."""
    p = advance(ProfilePoint(5.0, 100.0, 15.0, 40.0), -11.0, 3.0, -1)
    assert (p.t_s, p.x_ft, p.v_mph, p.bcp_psi) == pytest.approx((7.0, 78.0, 0.0, 40.0), rel=REL)


def test_standing_train_has_a_one_point_profile() -> None:
    """v = 0 now: the profile is the current point and the stop is the head location."""
    c = manifest()
    prof = penalty_profile(c, FLAT, 1234.0, 0.0, AirBrakeState.charged(90.0), air_of(c))
    assert len(prof.points) == 1 and prof.stopped and prof.stop_ft == 1234.0


def test_unfinished_profile_has_an_infinite_stop() -> None:
    """A prediction cut by max_steps before v = 0 is open: stop_ft is inf ahead."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    fwd = penalty_profile(c, FLAT, 0.0, 50.0, brake, air, max_steps=5)
    rev = penalty_profile(c, FLAT, 0.0, 50.0, brake, air, direction=-1, max_steps=5)
    assert not fwd.stopped and fwd.stop_ft == math.inf and rev.stop_ft == -math.inf
    assert fwd.position_at_speed_ft(10.0) == math.inf


def test_speed_at_and_position_at_speed_on_a_hand_profile() -> None:
    """Constant deceleration from 40 mph over 1600 ft: 20 mph at 1200 ft (v^2 linear in x)."""
    prof = BrakingProfile((ProfilePoint(0.0, 0.0, 40.0, 0.0), ProfilePoint(10.0, 1600.0, 0.0,
                                                                           0.0)))
    assert prof.speed_at_mph(1200.0) == pytest.approx(20.0, rel=REL)
    assert prof.position_at_speed_ft(20.0) == pytest.approx(1200.0, rel=REL)
    assert prof.position_at_speed_ft(50.0) == 0.0  # already below
    assert prof.speed_at_mph(-10.0) == 40.0  # behind the head: current speed


@pytest.mark.parametrize(
    "call",
    [
        lambda c, b, a: penalty_profile(c, FLAT, 0.0, -1.0, b, a),
        lambda c, b, a: penalty_profile(c, FLAT, 0.0, 10.0, b, a, direction=0),
        lambda c, b, a: emergency_profile(c, FLAT, 0.0, 10.0, b, a, dt_s=0.0),
        lambda c, b, a: emergency_profile(c, FLAT, math.nan, 10.0, b, a),
        lambda c, b, a: penalty_profile(c, FLAT, 0.0, 10.0, b, a, max_steps=0),
    ],
)
def test_bad_inputs_raise(call: Callable[[Consist, AirBrakeState, AirBrakeParams], object]) -> None:
    """Negative speed, a direction other than +-1, dt <= 0, NaN location, no steps: ValueError."""
    c = small()
    with pytest.raises(ValueError):
        call(c, AirBrakeState.charged(90.0), air_of(c))


def test_profile_points_must_advance() -> None:
    """A profile whose head moves backwards, or time stands still, is rejected."""
    a = ProfilePoint(0.0, 0.0, 10.0, 0.0)
    with pytest.raises(ValueError):
        BrakingProfile((a, ProfilePoint(1.0, -5.0, 5.0, 0.0)))
    with pytest.raises(ValueError):
        BrakingProfile((a, ProfilePoint(0.0, 5.0, 5.0, 0.0)))
    with pytest.raises(ValueError):
        BrakingProfile(())


# --- hypothesis invariants -----------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(v_mph=st.floats(1.0, 70.0), grade_pct=st.floats(0.0, 2.0))
def test_speed_never_rises_without_a_downgrade(v_mph: float, grade_pct: float) -> None:
    """Level or uphill, the predicted speed is non-increasing and the head never backs up."""
    c = manifest()
    prof = penalty_profile(c, grade(grade_pct), 0.0, v_mph, AirBrakeState.charged(90.0),
                           air_of(c))
    assert prof.stopped
    assert all(q.v_mph <= p.v_mph for p, q in zip(prof.points, prof.points[1:], strict=False))
    assert all(q.x_ft >= p.x_ft for p, q in zip(prof.points, prof.points[1:], strict=False))


@settings(max_examples=25, deadline=None)
@given(v1=st.floats(1.0, 70.0), v2=st.floats(1.0, 70.0))
def test_stop_distance_grows_with_speed(v1: float, v2: float) -> None:
    """A faster train stops farther away (same brake, same track)."""
    c = manifest()
    brake, air = AirBrakeState.charged(90.0), air_of(c)
    lo, hi = sorted((v1, v2))
    d_lo = penalty_profile(c, FLAT, 0.0, lo, brake, air).stop_ft
    d_hi = penalty_profile(c, FLAT, 0.0, hi, brake, air).stop_ft
    assert d_lo <= d_hi


@settings(max_examples=50, deadline=None)
@given(v_tgt=st.floats(0.5, 49.5))
def test_position_at_speed_inverts_speed_at(v_tgt: float) -> None:
    """speed_at_mph(position_at_speed_ft(v)) == v on a level penalty profile."""
    c = manifest()
    prof = penalty_profile(c, FLAT, 0.0, 50.0, AirBrakeState.charged(90.0), air_of(c))
    assert prof.speed_at_mph(prof.position_at_speed_ft(v_tgt)) == pytest.approx(v_tgt, rel=1e-9)
