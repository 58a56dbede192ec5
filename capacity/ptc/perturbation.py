"""True/nominal parameter factors of a freight train, TTCI PBEA v3.3 F2 ("true train").

The F2 method runs the nominal prediction against trains whose uncertain parameters scatter
around it.  A :class:`Perturbation` holds one train's factors, :func:`draw_perturbation` draws
one from a seeded ``numpy.random.Generator`` with the :class:`Spreads`; the factors multiply:
``brake_force`` F_B,SHOE (F_B,NOM and rigging efficiency, F3.1.1/F3.3.5), ``cof``
COF_SHOE,WHEEL (F3.5.4), ``t_apply`` every propagation time of the air brake (F3.1.1/F3.3),
``weight`` W_TRAIN in mass, grade, curve and Davis terms (F3.5.2/F3.5.3), ``resistance`` F_RES
(F3.5.3).  Used by the validation harness (capacity.ptc.validation) and by the simulated
freight trains (capacity.ptc.driving).

:data:`DEFAULT_SPREADS`: normal, mean 1, standard deviations 7.5 % brake force, 5 % COF,
10 % propagation time, 3 % weight, 15 % resistance, truncated at 3 sigma -- engineering guesses
(the spec does not publish its Monte Carlo inputs).

>>> p = Perturbation()
>>> p.brake_force, p.is_nominal
(1.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Final

import numpy as np

from capacity.ptc import constants as k
from capacity.ptc.airbrake import AirBrakeParams
from capacity.ptc.consist import Consist
from capacity.ptc.forces import (
    brake_shoe_cof,
    curve_force_lbf,
    davis_resistance_lbf,
    grade_force_lbf,
)
from capacity.ptc.profile import ProfilePoint
from capacity.ptc.track import TrackProfile, average_curvature_deg_per_100ft, average_grade_pct

#: Truncation of the normal draws, in standard deviations (our choice).
TRUNCATE_SIGMA: Final = 3.0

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


def true_air(air: AirBrakeParams, factor: float) -> AirBrakeParams:
    """Every propagation time of F3.3 scaled by the true/nominal ``factor``."""
    return replace(air, t_apply_s=air.t_apply_s * factor,
                   t_apply_quickserv_s=air.t_apply_quickserv_s * factor,
                   t_apply_emg_s=air.t_apply_emg_s * factor)


def true_net_force_lbf(consist: Consist, p: Perturbation, v_mph: float, grade_pct: float,
                       crv: float, shoe_lbf: float) -> float:
    """F_NET - F_LOC of the true train (F3.5.2-F3.5.4) with the factors applied, lbf.

    ``shoe_lbf`` is F_B,SHOE from the nominal F_B,NOM; the true brake force, friction, weight
    (grade, curve, Davis) and resistance scale it as the module docstring says.
    """
    w_tons = consist.w_train_tons * p.weight
    f_res = p.resistance * davis_resistance_lbf(w_tons, consist.n_axles_total, consist.n_locs,
                                                consist.n_cars, v_mph)
    f_brk = -shoe_lbf * p.brake_force * brake_shoe_cof(v_mph) * p.cof
    return grade_force_lbf(w_tons, grade_pct) + curve_force_lbf(w_tons, crv) + f_res + f_brk


def true_mass_slug(consist: Consist, p: Perturbation) -> float:
    """m = W_TRAIN (lb) / g (F3.9), of the true train."""
    return consist.w_train_tons * p.weight * k.LB_PER_TON / k.G_FTPS2


def true_acceleration_ftps2(consist: Consist, p: Perturbation, profile: TrackProfile,
                            point: ProfilePoint, shoe_lbf: float, direction: int) -> float:
    """a = F_NET / m (F3.5, F3.9) of the true train at a profile point, ft/s^2; F_LOC = 0.

    Grade and curvature under the train there (F3.4); ``shoe_lbf`` as true_net_force_lbf.
    """
    tail_ft = point.x_ft - direction * consist.length_ft
    grade = average_grade_pct(profile, point.x_ft, tail_ft)
    crv = average_curvature_deg_per_100ft(profile, point.x_ft, tail_ft)
    f_net = true_net_force_lbf(consist, p, point.v_mph, grade, crv, shoe_lbf)
    return f_net / true_mass_slug(consist, p)
