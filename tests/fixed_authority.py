"""A signalling scheme for integration tests: every train gets the same fixed end of authority."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from traci_control.schemes import FloatArray


@dataclass(frozen=True)
class FixedAuthority:
    """Grants every train the same MA, ``ma_m``."""

    ma_m: float

    def authorities_m(self, fronts_m: FloatArray, tails_m: FloatArray) -> FloatArray:
        return np.full_like(fronts_m, self.ma_m)
