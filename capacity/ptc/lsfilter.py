"""Least-squares regression line filter, TTCI PBEA v3.3 F3.12.

Used by F3.6 (dynamic brake), F3.7 (propagation time) and F3.8 (brake efficiency).  The filter
is unit-agnostic: the slope is in sample units per time unit.  Two forms are given: the pure
function :func:`least_squares_line` on whole sequences, and the running sums
:class:`LeastSquaresSums` with the pure update :func:`add_sample`, for callers that add one
sample per main-process iteration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LeastSquaresLine:
    """The fitted line s = b + m*t of F3.12 (slope ``m``, intercept ``b``)."""

    m: float
    b: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.m) and math.isfinite(self.b)):
            raise ValueError(f"slope and intercept must be finite, got m={self.m}, b={self.b}")

    def at(self, t: float) -> float:
        """Value of the line at time ``t``.

        >>> LeastSquaresLine(m=2.0, b=1.0).at(4.0)
        9.0
        """
        return self.b + self.m * t


@dataclass(frozen=True, slots=True)
class LeastSquaresSums:
    """The F3.12 sums X_1 = N, X_2 = X_3 = sum t, X_4 = sum t^2, Y_1 = sum s, Y_2 = sum t*s."""

    x1: int = 0
    x2: float = 0.0
    x4: float = 0.0
    y1: float = 0.0
    y2: float = 0.0

    def __post_init__(self) -> None:
        if self.x1 < 0:
            raise ValueError(f"X_1 (sample count) must be >= 0, got {self.x1}")
        if self.x4 < 0.0:
            raise ValueError(f"X_4 (sum of t^2) must be >= 0, got {self.x4}")

    @property
    def x3(self) -> float:
        """X_3 = X_2 (F3.12)."""
        return self.x2

    @property
    def z(self) -> float:
        """Z = X_1*X_4 - X_2*X_3 (F3.12); zero when all t are equal."""
        return self.x1 * self.x4 - self.x2 * self.x3

    def line(self) -> LeastSquaresLine:
        """Slope m = (X_1*Y_2 - X_2*Y_1)/Z and intercept b = (X_4*Y_1 - X_3*Y_2)/Z (F3.12).

        Raises ``ValueError`` when Z = 0 (fewer than two distinct times).
        """
        z = self.z
        if self.x1 < 2 or z == 0.0:
            raise ValueError("the least-squares line needs at least two distinct times")
        return LeastSquaresLine(
            m=(self.x1 * self.y2 - self.x2 * self.y1) / z,
            b=(self.x4 * self.y1 - self.x3 * self.y2) / z,
        )


def add_sample(sums: LeastSquaresSums, t: float, s: float) -> LeastSquaresSums:
    """Sums with one more sample (t, s) added (F3.12); pure.

    >>> sums = add_sample(add_sample(LeastSquaresSums(), 0.0, 1.0), 1.0, 3.0)
    >>> sums.line()
    LeastSquaresLine(m=2.0, b=1.0)
    """
    if not (math.isfinite(t) and math.isfinite(s)):
        raise ValueError(f"t and s must be finite, got {t}, {s}")
    return LeastSquaresSums(
        x1=sums.x1 + 1, x2=sums.x2 + t, x4=sums.x4 + t * t, y1=sums.y1 + s, y2=sums.y2 + t * s
    )


def least_squares_line(t: Sequence[float], s: Sequence[float]) -> LeastSquaresLine:
    """Least-squares line through samples ``s`` at times ``t``, TTCI PBEA v3.3 F3.12.

    t = 0, 1, 2 and s = 1, 2, 4: X_1 = 3, X_2 = 3, X_4 = 5, Y_1 = 7, Y_2 = 10, Z = 15 - 9 = 6,
    m = (3*10 - 3*7)/6 = 1.5, b = (5*7 - 3*10)/6 = 5/6.

    >>> line = least_squares_line([0.0, 1.0, 2.0], [1.0, 2.0, 4.0])
    >>> line.m, round(line.b, 12)
    (1.5, 0.833333333333)
    """
    if len(t) != len(s):
        raise ValueError(f"t and s differ in length: {len(t)} != {len(s)}")
    sums = LeastSquaresSums()
    for t_i, s_i in zip(t, s, strict=True):
        sums = add_sample(sums, t_i, s_i)
    return sums.line()


def index_times(n: int) -> list[float]:
    """Times t_i = i - 1 for i = 1..N, the sample index used by F3.6 and F3.8.

    >>> index_times(3)
    [0.0, 1.0, 2.0]
    """
    return [float(i) for i in range(n)]
