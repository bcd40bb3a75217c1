"""The ablation's statistics against closed forms and a naive numerical reference."""

import math
import random

import pytest

from uadlib.ablate.stats import betainc, plateau_at, plateau_reached, t_two_sided_p, welch


def _t_tail_by_integration(t: float, df: float, steps: int = 20000) -> float:
    """P(|T| >= |t|) by Simpson's rule on the t density over [0, |t|] (the naive reference)."""
    c = math.exp(math.lgamma((df + 1) / 2) - math.lgamma(df / 2)) / math.sqrt(df * math.pi)
    h = abs(t) / steps
    total = 0.0
    for i in range(steps + 1):
        x = i * h
        w = 1 if i in (0, steps) else (4 if i % 2 else 2)
        total += w * c * (1 + x * x / df) ** (-(df + 1) / 2)
    return 1.0 - 2.0 * total * h / 3.0


@pytest.mark.parametrize("x", [0.0, 0.13, 0.5, 0.91, 1.0])
def test_betainc_with_a_and_b_one_is_x(x):
    assert betainc(1.0, 1.0, x) == pytest.approx(x, abs=1e-12)


@pytest.mark.parametrize("a", [0.5, 2.0, 7.5])
def test_betainc_is_a_half_at_the_middle_of_a_symmetric_beta(a):
    assert betainc(a, a, 0.5) == pytest.approx(0.5, abs=1e-12)


def test_betainc_refuses_x_outside_the_unit_interval():
    with pytest.raises(ValueError, match="0 <= x <= 1"):
        betainc(1.0, 1.0, 1.5)


@pytest.mark.parametrize("t", [0.3, 1.0, 4.0])
def test_t_with_one_degree_of_freedom_is_the_cauchy_tail(t):
    assert t_two_sided_p(t, 1.0) == pytest.approx(1 - 2 / math.pi * math.atan(t), abs=1e-12)


@pytest.mark.parametrize("t", [0.5, 2.0, 9.0])
def test_t_with_two_degrees_of_freedom_has_its_closed_form(t):
    assert t_two_sided_p(t, 2.0) == pytest.approx(1 - t / math.sqrt(2 + t * t), abs=1e-12)


@pytest.mark.parametrize(("t", "df"), [(2.228, 10.0), (1.1, 3.7), (3.674, 4.0), (0.2, 25.0)])
def test_t_tail_matches_numerical_integration(t, df):
    assert t_two_sided_p(t, df) == pytest.approx(_t_tail_by_integration(t, df), abs=1e-7)


def test_the_five_percent_critical_value_of_ten_degrees_of_freedom():
    assert t_two_sided_p(2.228139, 10.0) == pytest.approx(0.05, abs=1e-6)


def test_welch_on_a_hand_computed_case():
    # means 2 and 5, variances 1 and 1: se^2 = 2/3, t = -3 / sqrt(2/3), df = (2/3)^2 / (2 * (1/3)^2 / 2) = 4
    test = welch([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert test is not None
    assert test.diff == pytest.approx(-3.0)
    assert test.t == pytest.approx(-3.0 / math.sqrt(2.0 / 3.0))
    assert test.df == pytest.approx(4.0)
    assert test.p == pytest.approx(_t_tail_by_integration(test.t, 4.0), abs=1e-7)
    assert test.significant()


def test_welch_degrees_of_freedom_fall_with_unequal_variances():
    test = welch([0.50, 0.51, 0.49], [0.40, 0.60, 0.45, 0.70])
    assert test is not None and 2.9 < test.df < 4.0  # Welch-Satterthwaite: near the noisier sample's n - 1
    assert not test.significant()


def test_welch_needs_two_seeds_each():
    assert welch([0.5], [0.4, 0.6]) is None


def test_welch_without_spread_is_decided_by_the_means():
    assert welch([0.5, 0.5], [0.5, 0.5]).p == 1.0
    assert welch([0.6, 0.6], [0.5, 0.5]).p == 0.0


def test_plateau_compares_the_last_window_with_the_one_before():
    rising = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert not plateau_reached(rising, window=3, tolerance=0.01)
    flat = [0.1, 0.5, 0.51, 0.50, 0.505, 0.51, 0.50]
    assert plateau_reached(flat, window=3, tolerance=0.01)  # mean(0.50, 0.505, 0.51)... vs the 3 before
    assert not plateau_reached(flat[:5], window=3, tolerance=0.01)  # fewer than 2 windows
    assert plateau_reached([0.3, 0.305], window=1, tolerance=0.01)
    assert not plateau_reached([0.3, 0.32], window=1, tolerance=0.01)


# A seed's validation mAP50 over 22 epochs (a UGDConv arm): still climbing, with two bad epochs at the end.
DIP = [0.0, 0.0, 0.006, 0.006, 0.04, 0.042, 0.086, 0.142, 0.15, 0.139, 0.209, 0.206, 0.239, 0.2, 0.25, 0.285]
DIP += [0.243, 0.291, 0.275, 0.295, 0.15, 0.182]


def _first_plateau(values, window, tolerance, min_epochs=0):
    """The reference: the first n where both the curve and its running maximum meet the window criterion."""
    for n in range(max(1, min_epochs), len(values) + 1):
        head = values[:n]
        best = [max(head[: i + 1]) for i in range(n)]
        if plateau_reached(head, window, tolerance) and plateau_reached(best, window, tolerance):
            return n
    return None


def test_a_dip_is_not_a_plateau_but_a_flat_best_is():
    assert plateau_reached(DIP, window=5, tolerance=0.01)  # the curve alone: 0.239 against 0.243
    assert plateau_at(DIP, window=5, tolerance=0.01) is None  # the best so far rose 3.4 points
    flat = DIP + [0.30, 0.294, 0.296, 0.298, 0.297, 0.295, 0.299, 0.296, 0.298, 0.297, 0.296]
    n = plateau_at(flat, window=5, tolerance=0.01)
    assert n == _first_plateau(flat, 5, 0.01) and n is not None and n > len(DIP)
    assert plateau_reached(flat[:n], 5, 0.01)


def test_plateau_at_matches_the_reference_on_random_curves():
    rng = random.Random(0)
    for _ in range(200):
        values = [min(1.0, 0.05 * i**0.5 + rng.gauss(0, 0.02)) for i in range(rng.randint(2, 40))]
        window, tolerance = rng.randint(1, 6), rng.choice([0.005, 0.01, 0.03])
        assert plateau_at(values, window, tolerance) == _first_plateau(values, window, tolerance)


def test_no_plateau_before_min_epochs():
    flat = [0.3] * 30
    assert plateau_at(flat, 5, 0.01) == 10
    assert plateau_at(flat, 5, 0.01, min_epochs=25) == 25
    assert plateau_at(flat, 5, 0.01, min_epochs=31) is None  # not trained that far yet
    rng = random.Random(1)
    for _ in range(100):
        values = [min(1.0, 0.05 * i**0.5 + rng.gauss(0, 0.02)) for i in range(rng.randint(2, 40))]
        least = rng.randint(0, 40)
        assert plateau_at(values, 3, 0.01, least) == _first_plateau(values, 3, 0.01, least)
