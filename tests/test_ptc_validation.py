"""Validation harness (TTCI PBEA v3.3 F2): true train with perturbed parameters vs the algorithm."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from capacity.ptc.case import PtcCase, load_ptc_case
from capacity.ptc.profile import FTPS_PER_MPH, penalty_profile
from capacity.ptc.validation import (
    PERCENTILES,
    TRUNCATE_SIGMA,
    Perturbation,
    Spreads,
    draw_perturbation,
    run_trials,
    summary,
    trial,
    true_penalty_stop_ft,
    true_stop_ft,
    uniform_grade_track,
)

STUDIES = Path(__file__).resolve().parents[1] / "studies" / "ptc"
TYPES = ("unit", "unit_aluminum_coal", "manifest", "intermodal")
CASES = {name: load_ptc_case(STUDIES / f"{name}.toml") for name in TYPES}
EXACT_FT = 1e-6  # same float operations as penalty_profile: equal up to rounding


def stop_from(case: PtcCase, pert: Perturbation, grade_pct: float = -0.5,
              v_mph: float = 45.0) -> float:
    """The true penalty stop from head 0 on a uniform grade."""
    return true_penalty_stop_ft(case.consist, uniform_grade_track(grade_pct), 0.0, v_mph,
                                case.brake, case.air, pert)


@pytest.mark.parametrize("name", TYPES)
@pytest.mark.parametrize(("grade_pct", "v_mph"), [(-1.0, 60.0), (0.0, 20.0), (0.8, 40.0)])
def test_nominal_true_train_is_the_penalty_profile(name: str, grade_pct: float,
                                                   v_mph: float) -> None:
    """All-ones perturbation: the true train integrates exactly the F3.9 penalty profile."""
    case = CASES[name]
    track = uniform_grade_track(grade_pct)
    nominal = penalty_profile(case.consist, track, 0.0, v_mph, case.brake, case.air)
    assert stop_from(case, Perturbation(), grade_pct, v_mph) == pytest.approx(
        nominal.stop_ft, abs=EXACT_FT)


@pytest.mark.parametrize("name", TYPES)
@pytest.mark.parametrize("phase", [0.02, 0.37, 0.99])
def test_nominal_trial_stops_short_by_the_offset_within_one_step(name: str, phase: float) -> None:
    """All-ones: stop where predict said; target - stop in [TO - v dt, TO] (1 Hz sampling)."""
    v_mph = 35.0
    t = trial(CASES[name], v_mph, 0.4, Perturbation(), phase=phase)
    step_ft = v_mph * FTPS_PER_MPH * 1.0
    assert t.stop_ft == pytest.approx(t.predicted_stop_ft, abs=EXACT_FT)
    assert t.target_offset_ft - step_ft - EXACT_FT <= t.short_ft <= t.target_offset_ft + EXACT_FT
    assert t.short_ft == pytest.approx(t.target_offset_ft - (1.0 - phase) * step_ft, abs=1e-3)


def test_true_stop_ft_is_the_trial_stop() -> None:
    """true_stop_ft is the stop location of the same trial."""
    case, pert = CASES["manifest"], Perturbation(brake_force=0.9)
    assert true_stop_ft(case, 30.0, 0.0, pert) == trial(case, 30.0, 0.0, pert).stop_ft


@settings(max_examples=15, deadline=None)
@given(st.floats(0.7, 1.3), st.floats(0.7, 1.3), st.sampled_from(TYPES),
       st.floats(-1.0, 1.0))
def test_weaker_true_brakes_stop_later(a: float, b: float, name: str, grade_pct: float) -> None:
    """Less brake force or less COF on the true train never stops it sooner."""
    weak, strong = min(a, b), max(a, b)
    case = CASES[name]
    assert (stop_from(case, Perturbation(brake_force=weak), grade_pct)
            >= stop_from(case, Perturbation(brake_force=strong), grade_pct) - EXACT_FT)
    assert (stop_from(case, Perturbation(cof=weak), grade_pct)
            >= stop_from(case, Perturbation(cof=strong), grade_pct) - EXACT_FT)


def test_slower_propagation_stops_later() -> None:
    """A longer true T_APPLY builds BCP later, so the train runs further."""
    case = CASES["unit"]
    assert stop_from(case, Perturbation(t_apply=1.2)) > stop_from(case, Perturbation())


def test_enforcement_point_does_not_depend_on_the_true_train() -> None:
    """The algorithm sees only nominal data: same enforcement, different stop."""
    case = CASES["intermodal"]
    a = trial(case, 50.0, -0.3, Perturbation(), phase=0.5)
    b = trial(case, 50.0, -0.3, Perturbation(brake_force=0.8), phase=0.5)
    assert (a.enforce_ft, a.predicted_stop_ft) == (b.enforce_ft, b.predicted_stop_ft)
    assert b.stop_ft > a.stop_ft


def test_run_trials_is_deterministic_for_a_seed() -> None:
    """Same seed, same frame; another seed, other draws."""
    cases = [CASES["manifest"], CASES["intermodal"]]
    a = run_trials(cases, 3, np.random.default_rng(11))
    pd.testing.assert_frame_equal(a, run_trials(cases, 3, np.random.default_rng(11)))
    assert not a.equals(run_trials(cases, 3, np.random.default_rng(12)))
    assert list(a["train_type"]) == ["manifest"] * 3 + ["intermodal"] * 3
    assert (a["stopped_short"] == (a["short_ft"] > 0.0)).all()
    assert a["v_mph"].between(20.0, 60.0).all() and a["grade_pct"].between(-1.0, 1.0).all()


def test_draws_stay_within_the_truncation() -> None:
    """Each factor ~ N(1, spread) clipped at 3 sigma; the sample mean is near 1."""
    spreads = Spreads()
    rng = np.random.default_rng(3)
    draws = pd.DataFrame([vars_of(draw_perturbation(rng, spreads)) for _ in range(2000)])
    for name, column in draws.items():
        sd = getattr(spreads, str(name))
        assert column.between(1.0 - TRUNCATE_SIGMA * sd, 1.0 + TRUNCATE_SIGMA * sd).all()
        assert column.mean() == pytest.approx(1.0, abs=4.0 * sd / math.sqrt(len(column)))
        assert column.std() == pytest.approx(sd, rel=0.1)


def vars_of(p: Perturbation) -> dict[str, float]:
    return {name: getattr(p, name) for name in ("brake_force", "cof", "t_apply", "weight",
                                                  "resistance")}


def test_summary_columns_and_values() -> None:
    """One row per train type in order; the overrun is 0 when every train stopped short."""
    frame = pd.DataFrame({"train_type": ["x", "x", "y", "y"],
                          "short_ft": [10.0, 30.0, -5.0, 15.0]})
    s = summary(frame)
    expected = ["trials", "pct_short", "worst_overrun_ft", "min_short_ft", "mean_short_ft",
                *(f"p{q:02d}_short_ft" for q in PERCENTILES)]
    assert list(s.columns) == expected and list(s.index) == ["x", "y"]
    assert s.loc["x", "worst_overrun_ft"] == 0.0 and s.loc["y", "worst_overrun_ft"] == 5.0
    assert s.loc["x", "pct_short"] == 100.0 and s.loc["y", "pct_short"] == 50.0
    assert s.loc["x", "mean_short_ft"] == 20.0 and s.loc["x", "p50_short_ft"] == 20.0


def test_summary_of_a_real_run() -> None:
    """Every train type of the frame is summarised with its trial count."""
    frame = run_trials([CASES["unit"]], 2, np.random.default_rng(0))
    s = summary(frame)
    assert s.loc["unit", "trials"] == 2
    assert 0.0 <= s.loc["unit", "pct_short"] <= 100.0


def test_inputs_are_validated() -> None:
    """Factors must be positive; spreads must keep a 3-sigma draw positive; v > 0."""
    with pytest.raises(ValueError, match="brake_force"):
        Perturbation(brake_force=0.0)
    with pytest.raises(ValueError, match="cof"):
        Perturbation(cof=math.nan)
    with pytest.raises(ValueError, match="weight"):
        Spreads(weight=0.5)
    with pytest.raises(ValueError, match="v_mph"):
        trial(CASES["unit"], 0.0, 0.0, Perturbation())
    with pytest.raises(ValueError, match="n must be"):
        run_trials([CASES["unit"]], 0, np.random.default_rng(0))


def test_a_stopped_train_stays_where_it_is() -> None:
    """v = 0 at the enforcement: the stop is the current location."""
    case = CASES["unit"]
    assert true_penalty_stop_ft(case.consist, uniform_grade_track(-1.0), 123.0, 0.0,
                                case.brake, case.air, Perturbation()) == 123.0
