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
from dataclasses import dataclass, fields
from typing import Final

import numpy as np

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
