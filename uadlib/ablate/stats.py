"""The statistics an ablation table needs: the plateau criterion and Welch's t-test between two arms.

Welch's test compares two arms' per-seed scores without assuming equal variances; its p-value comes
from Student's t distribution with the Welch-Satterthwaite degrees of freedom, whose CDF is the
regularized incomplete beta function evaluated here by its continued fraction (no scipy needed).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass


def plateau_reached(values: Sequence[float], window: int, tolerance: float) -> bool:
    """True when the mean of the last ``window`` values is within ``tolerance`` of the mean of the
    ``window`` before them (so at least ``2 * window`` values are needed)."""
    if window < 1 or len(values) < 2 * window:
        return False
    last = values[-window:]
    before = values[-2 * window : -window]
    return abs(sum(last) / window - sum(before) / window) <= tolerance


def plateau_at(values: Sequence[float], window: int, tolerance: float, min_epochs: int = 0) -> int | None:
    """The first count ``n`` of epochs (at least ``min_epochs``) after which ``values[:n]`` has plateaued,
    None if it has not: the criterion of :func:`plateau_reached` holds for the curve and for its
    best-so-far (running maximum).

    The curve alone reads a plateau into a dip: a curve still climbing whose last window falls back to
    the mean of the one before for a bad epoch or two (0.29, 0.28, 0.30, 0.15, 0.18 after 0.24, 0.20,
    0.25, 0.29, 0.24) meets it. The best-so-far, which is what a seed reports (its best checkpoint), rose
    3.4 points between those windows; it flattens only once new bests stop coming.
    """
    best = list(itertools.accumulate(values, max))
    for n in range(max(2 * window, min_epochs), len(values) + 1):
        if plateau_reached(values[:n], window, tolerance) and plateau_reached(best[:n], window, tolerance):
            return n
    return None


def _beta_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of the incomplete beta function (modified Lentz), valid for x < (a+1)/(a+b+2)."""
    tiny, eps = 1e-300, 1e-15
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        for num in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < eps:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """The regularized incomplete beta function I_x(a, b) for a, b > 0 and 0 <= x <= 1."""
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"betainc needs 0 <= x <= 1, got {x}")
    if x in (0.0, 1.0):
        return x
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_fraction(a, b, x) / a
    return 1.0 - math.exp(log_front) * _beta_fraction(b, a, 1.0 - x) / b


def t_two_sided_p(t: float, df: float) -> float:
    """P(|T| >= |t|) for Student's t with ``df`` degrees of freedom."""
    if df <= 0:
        raise ValueError(f"degrees of freedom must be > 0, got {df}")
    if math.isinf(t):
        return 0.0
    return betainc(df / 2.0, 0.5, df / (df + t * t))


@dataclass(frozen=True)
class Welch:
    """Welch's two-sample t-test of ``mean(a) - mean(b)``."""

    diff: float
    t: float
    df: float
    p: float

    def significant(self, alpha: float = 0.05) -> bool:
        return self.p < alpha


def welch(a: Sequence[float], b: Sequence[float]) -> Welch | None:
    """Welch's t-test of two samples; None when either has fewer than two values.

    Two samples without any spread (every seed equal in both) give p = 1 when their means are equal
    and p = 0 otherwise: the difference then exceeds a spread of zero.
    """
    if len(a) < 2 or len(b) < 2:
        return None
    na, nb = len(a), len(b)
    ma, mb = sum(a) / na, sum(b) / nb
    va = sum((x - ma) ** 2 for x in a) / (na - 1)
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1)
    se2 = va / na + vb / nb
    diff = ma - mb
    if se2 == 0.0:
        return Welch(diff, math.copysign(math.inf, diff) if diff else 0.0, float(na + nb - 2), 0.0 if diff else 1.0)
    t = diff / math.sqrt(se2)
    df = se2**2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1))
    return Welch(diff, t, df, t_two_sided_p(t, df))
