"""Validation harness for the enforcement algorithm, TTCI PBEA v3.3 F2 (Monte Carlo "true train").

F2: the nominal prediction sits at the mean of the stopping-location distribution, and the
target offset (F3.10, a regression of a Monte Carlo analysis) moves the target so that the train
stops short of it 99.5 % of the time.  This module runs that experiment against our
implementation:

1. a *true train* has the consist's physics (F3.3 air brake, F3.5 forces, F3.9 integration) with
   its uncertain parameters scaled by a :class:`Perturbation`, drawn by :func:`draw_perturbation`
   from a seeded ``numpy.random.Generator`` with the :class:`Spreads` below;
2. the enforcement algorithm, with the *nominal* parameters, monitors it once a second
   (:func:`capacity.ptc.enforcement.predict`, one zero-speed target) until it enforces;
3. the true train then makes the penalty application (head-end BPP -4 psi/s, F3.9) with its own
   parameters and runs to a stop (:func:`true_penalty_stop_ft`); ``short_ft`` = target - stop.

Driving model and choices (ours; the spec describes no harness beyond F2):

- Approach at constant speed with the brakes released and charged (F_LOC balances grade and
  resistance), on a uniform-grade tangent track (:func:`uniform_grade_track`); no dynamic brake.
- The target is placed ``stop distance + TO + (LEAD_STEPS + phase) * v * dt`` ahead of the
  start, ``phase`` ~ U(0, 1): the 1 Hz sampling lands anywhere in the last second before the
  margin turns negative, so the enforcement comes up to one step (v * dt) late, as on a train.
- The penalty application starts at the enforcing iteration with no further latency.  Only the
  penalty stop is measured: the emergency back-up of F3.2.7 is not applied to the true train,
  since F3.10's offset is meant to cover the penalty stop alone.
- The perturbation factors multiply: ``brake_force`` F_B,SHOE (F_B,NOM and rigging efficiency,
  F3.1.1/F3.3.5), ``cof`` COF_SHOE,WHEEL (F3.5.4), ``t_apply`` every propagation time of
  :class:`AirBrakeParams` (F3.1.1/F3.3), ``weight`` W_TRAIN in mass, grade, curve and Davis
  terms (F3.5.2/F3.5.3), ``resistance`` F_RES (F3.5.3).  The true brake force does not follow
  the weight: the shoes are the cars' hardware, not the declared load.
- :data:`DEFAULT_SPREADS`: normal, mean 1, standard deviations 7.5 % brake force, 5 % COF,
  10 % propagation time, 3 % weight, 15 % resistance, truncated at 3 sigma.  They are our
  engineering guesses (the spec does not publish its Monte Carlo inputs); pass your own.

>>> p = Perturbation()
>>> p.brake_force, p.is_nominal
(1.0, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Final

import numpy as np
import pandas as pd

from capacity.ptc import airbrake
from capacity.ptc import constants as k
from capacity.ptc.airbrake import AirBrakeParams, AirBrakeState
from capacity.ptc.case import PtcCase
from capacity.ptc.consist import Consist
from capacity.ptc.enforcement import Prediction, Target, decide, predict
from capacity.ptc.forces import (
    brake_shoe_cof,
    curve_force_lbf,
    davis_resistance_lbf,
    grade_force_lbf,
)
from capacity.ptc.profile import (
    BPP_PENALTY_RATE_PSI_S,
    DEFAULT_DT_S,
    DEFAULT_MAX_STEPS,
    FTPS_PER_MPH,
    ProfilePoint,
    advance,
)
from capacity.ptc.track import (
    PiecewiseProfile,
    TrackProfile,
    average_curvature_deg_per_100ft,
    average_grade_pct,
)

__all__ = [
    "DEFAULT_SPREADS",
    "LEAD_STEPS",
    "Perturbation",
    "Spreads",
    "Trial",
    "draw_perturbation",
    "run_trials",
    "summary",
    "trial",
    "true_penalty_stop_ft",
    "true_stop_ft",
    "uniform_grade_track",
]

#: Monitoring iterations without enforcement before the one that enforces (our choice).
LEAD_STEPS: Final = 2
#: Truncation of the normal draws, in standard deviations (our choice).
TRUNCATE_SIGMA: Final = 3.0
#: Far-away target for the calibration prediction (ft ahead), beyond any freight stop.
_FAR_FT: Final = 1.0e7
#: Percentiles of short_ft reported by :func:`summary`.
PERCENTILES: Final = (1, 5, 50, 95, 99)


@dataclass(frozen=True, slots=True)
class Perturbation:
    """True-train / nominal ratios of the uncertain parameters (see the module docstring)."""

    brake_force: float = 1.0
    cof: float = 1.0
    t_apply: float = 1.0
    weight: float = 1.0
    resistance: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{f.name} factor must be finite and > 0, got {value!r}")

    @property
    def is_nominal(self) -> bool:
        """True when every factor is exactly 1 (the true train is the nominal one)."""
        return all(getattr(self, f.name) == 1.0 for f in fields(self))


@dataclass(frozen=True, slots=True)
class Spreads:
    """Standard deviations of the :class:`Perturbation` factors (fractions of nominal).

    >>> Spreads().t_apply
    0.1
    """

    brake_force: float = 0.075
    cof: float = 0.05
    t_apply: float = 0.10
    weight: float = 0.03
    resistance: float = 0.15

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and 0.0 <= value * TRUNCATE_SIGMA < 1.0):
                raise ValueError(f"{f.name} spread must be in [0, 1/{TRUNCATE_SIGMA:g}), "
                                 f"got {value!r}")


DEFAULT_SPREADS: Final = Spreads()


def draw_perturbation(rng: np.random.Generator, spreads: Spreads = DEFAULT_SPREADS) -> Perturbation:
    """One true train: each factor ~ N(1, spread), clipped to 1 +- 3 spread.

    >>> a = draw_perturbation(np.random.default_rng(7))
    >>> a == draw_perturbation(np.random.default_rng(7)), a.is_nominal
    (True, False)
    >>> draw_perturbation(np.random.default_rng(7), Spreads(0, 0, 0, 0, 0)).is_nominal
    True
    """
    names = [f.name for f in fields(Spreads)]
    sd = np.array([getattr(spreads, n) for n in names])
    z = np.clip(rng.standard_normal(len(names)), -TRUNCATE_SIGMA, TRUNCATE_SIGMA)
    return Perturbation(**{n: float(v) for n, v in zip(names, 1.0 + sd * z, strict=True)})


def uniform_grade_track(grade_pct: float) -> PiecewiseProfile:
    """A tangent track of constant %Grd (positive uphill in +x), extended both ways (F3.4.1).

    >>> round(average_grade_pct(uniform_grade_track(-0.7), 5000.0, -1000.0), 12)
    -0.7
    """
    return PiecewiseProfile(((0.0, 0.0), (k.PERCENT, grade_pct)))


def _true_air(air: AirBrakeParams, factor: float) -> AirBrakeParams:
    """Every propagation time of F3.3 scaled by the true/nominal ``factor``."""
    return replace(air, t_apply_s=air.t_apply_s * factor,
                   t_apply_quickserv_s=air.t_apply_quickserv_s * factor,
                   t_apply_emg_s=air.t_apply_emg_s * factor)


def _true_acceleration_ftps2(consist: Consist, p: Perturbation, profile: TrackProfile,
                             point: ProfilePoint, shoe_lbf: float, direction: int) -> float:
    """a = F_NET / m (F3.5, F3.9) of the true train, ft/s^2 along the travel; F_LOC = 0."""
    tail_ft = point.x_ft - direction * consist.length_ft
    grade = average_grade_pct(profile, point.x_ft, tail_ft)
    crv = average_curvature_deg_per_100ft(profile, point.x_ft, tail_ft)
    w_tons, v = consist.w_train_tons * p.weight, point.v_mph
    f_res = p.resistance * davis_resistance_lbf(w_tons, consist.n_axles_total, consist.n_locs,
                                                consist.n_cars, v)
    f_brk = -shoe_lbf * brake_shoe_cof(v) * p.cof
    f_net = 0.0 + grade_force_lbf(w_tons, grade) + curve_force_lbf(w_tons, crv) + f_res + f_brk
    return f_net / (w_tons * k.LB_PER_TON / k.G_FTPS2)


def true_penalty_stop_ft(consist: Consist, profile: TrackProfile, head_ft: float, v_mph: float,
                         brake: AirBrakeState, air: AirBrakeParams, perturbation: Perturbation,
                         *, direction: int = 1, dt_s: float = DEFAULT_DT_S,
                         max_steps: int = DEFAULT_MAX_STEPS) -> float:
    """Where the true train stops after a penalty application made now (F3.9 physics), ft.

    The same integration as :func:`capacity.ptc.profile.penalty_profile` (BPP -4 psi/s driving
    :func:`airbrake.step`, :func:`advance` cut at v = 0), with the true parameters; +-inf if it
    has not stopped after ``max_steps``.
    """
    if v_mph == 0.0:
        return head_ft
    air_true, bpp_cur = _true_air(air, perturbation.t_apply), brake.brake_pipe.bpp_front_psi
    f_b_true = consist.f_b_nom * perturbation.brake_force
    shoe_lbf = airbrake.brake_shoe_force_lbf(f_b_true, brake.bcp_psi)
    point = ProfilePoint(0.0, head_ft, v_mph, brake.bcp_psi)
    for n in range(1, max_steps + 1):
        a_ftps2 = _true_acceleration_ftps2(consist, perturbation, profile, point, shoe_lbf,
                                           direction)
        point = advance(point, a_ftps2, dt_s, direction)
        if point.v_mph == 0.0:
            return point.x_ft
        bpp_t = max(bpp_cur - BPP_PENALTY_RATE_PSI_S * n * dt_s, 0.0)  # F3.9
        brake = airbrake.step(brake, bpp_t, None, dt_s, air_true)
        shoe_lbf = airbrake.brake_shoe_force_lbf(f_b_true, brake.bcp_psi)
    return direction * math.inf


@dataclass(frozen=True, slots=True)
class Trial:
    """One validation run: where the algorithm enforced, what it predicted, where the train stopped.

    Locations in ft along the track (the train runs toward +x from 0); ``short_ft`` > 0 is a stop
    short of the target, < 0 an overrun.
    """

    v_mph: float
    grade_pct: float
    target_ft: float
    enforce_ft: float
    enforce_t_s: float
    predicted_stop_ft: float
    target_offset_ft: float
    stop_ft: float
    n_predictions: int

    @property
    def short_ft(self) -> float:
        """Target - stop (ft): positive when the true train stopped short."""
        return self.target_ft - self.stop_ft


def _predict(case: PtcCase, track: TrackProfile, head_ft: float, v_mph: float,
             target: Target, dt_s: float) -> Prediction:
    """The nominal algorithm's F3.2.6 prediction at one monitoring iteration."""
    return predict(case.consist, track, head_ft, v_mph, case.brake, case.air, (target,),
                   loaded=case.loaded, power=case.power, dt_s=dt_s)


def _place_target(case: PtcCase, track: TrackProfile, v_mph: float, phase: float,
                  dt_s: float) -> Target:
    """Target ``stop + TO + (LEAD_STEPS + phase) v dt`` ahead of 0, from a calibration predict."""
    calib = _predict(case, track, 0.0, v_mph, Target(_FAR_FT), dt_s)
    lead_ft = (LEAD_STEPS + phase) * v_mph * FTPS_PER_MPH * dt_s
    first = calib.decisions[0]
    target = Target(calib.penalty.stop_ft + first.target_offset_ft + lead_ft, name="stop")
    if decide(target, calib.penalty, v_mph, first.target_offset_ft).enforce:
        raise RuntimeError("the target was placed inside the enforcement distance")
    return target


def trial(case: PtcCase, v_mph: float, grade_pct: float, perturbation: Perturbation, *,
          phase: float = 0.5, dt_s: float = DEFAULT_DT_S) -> Trial:
    """Monitor the constant-speed approach at 1/dt Hz until enforcement, then the true stop.

    ``case`` gives the consist, air brake state and F3.10 inputs; its own track, speed and
    targets are not used (a uniform ``grade_pct`` track, ``v_mph``, one zero-speed target).
    """
    if not (math.isfinite(v_mph) and v_mph > 0.0 and 0.0 <= phase < 1.0):
        raise ValueError(f"need v_mph > 0 and 0 <= phase < 1, got {v_mph}, {phase}")
    track = uniform_grade_track(grade_pct)
    target = _place_target(case, track, v_mph, phase, dt_s)
    step_ft = v_mph * FTPS_PER_MPH * dt_s
    for n in range(1, LEAD_STEPS + 3):
        head_ft = n * step_ft  # constant-speed approach: one step per iteration
        pred = _predict(case, track, head_ft, v_mph, target, dt_s)
        if pred.enforce:
            stop_ft = true_penalty_stop_ft(case.consist, track, head_ft, v_mph, case.brake,
                                           case.air, perturbation, dt_s=dt_s)
            return Trial(v_mph, grade_pct, target.position_ft, head_ft, n * dt_s,
                         pred.penalty.stop_ft, pred.decisions[0].target_offset_ft, stop_ft,
                         n + 1)
    raise RuntimeError(f"no enforcement within {LEAD_STEPS + 2} iterations")


def true_stop_ft(case: PtcCase, v_mph: float, grade_pct: float, perturbation: Perturbation, *,
                 phase: float = 0.5, dt_s: float = DEFAULT_DT_S) -> float:
    """The true train's stop location (ft) in one :func:`trial`."""
    return trial(case, v_mph, grade_pct, perturbation, phase=phase, dt_s=dt_s).stop_ft


def run_trials(cases: Sequence[PtcCase], n: int, rng: np.random.Generator, *,
               spreads: Spreads = DEFAULT_SPREADS,
               speed_range_mph: tuple[float, float] = (20.0, 60.0),
               grade_range_pct: tuple[float, float] = (-1.0, 1.0)) -> pd.DataFrame:
    """``n`` trials per case: v, grade, phase uniform, a perturbation each; one row per trial.

    Columns: train_type, trial, the :class:`Trial` fields, short_ft, stopped_short and the
    perturbation factors (``f_brake_force`` ...).  Same ``rng`` state, same frame.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rows = []
    for case in cases:
        for i in range(n):
            v_mph = float(rng.uniform(*speed_range_mph))
            grade_pct = float(rng.uniform(*grade_range_pct))
            phase = float(rng.uniform(0.0, 1.0))
            pert = draw_perturbation(rng, spreads)
            t = trial(case, v_mph, grade_pct, pert, phase=phase)
            rows.append({"train_type": case.train_type_key, "trial": i, **asdict(t),
                         "short_ft": t.short_ft, "stopped_short": t.short_ft > 0.0,
                         **{f"f_{name}": value for name, value in asdict(pert).items()}})
    return pd.DataFrame(rows)


def summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per train type: trials, pct_short, worst_overrun_ft (0 if none), short_ft statistics.

    >>> f = pd.DataFrame({"train_type": ["a"] * 4, "short_ft": [100.0, 50.0, -20.0, 10.0]})
    >>> s = summary(f)
    >>> s.loc["a", "trials"], s.loc["a", "pct_short"], s.loc["a", "worst_overrun_ft"]
    (np.int64(4), np.float64(75.0), np.float64(20.0))
    """
    grouped = frame.groupby("train_type", sort=False)["short_ft"]
    out = pd.DataFrame({
        "trials": grouped.size(),
        "pct_short": grouped.apply(lambda s: 100.0 * float((s > 0.0).mean())),
        "worst_overrun_ft": grouped.apply(lambda s: max(0.0, -float(s.min()))),
        "min_short_ft": grouped.min(),
        "mean_short_ft": grouped.mean(),
    })
    for q in PERCENTILES:
        out[f"p{q:02d}_short_ft"] = grouped.quantile(q / 100.0)
    return out
