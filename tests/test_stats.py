"""toolkit.stats against closed forms: Wilson's score interval written out, the issue's 73/2000."""

from __future__ import annotations

import math

import pytest

from toolkit.stats import decide_probability, fraction, runs_to_decide


def _wilson(k, n, z=1.959963984540054):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize("k,n", [(0, 5), (2, 5), (5, 5), (73, 2000), (1000, 2000)])
def test_wilson_matches_closed_form(k, n):
    fr = fraction(k, n)
    lo, hi = _wilson(k, n)
    assert fr.lo == pytest.approx(lo, abs=1e-12), f"Wilson lower end of {k}/{n}"
    assert fr.hi == pytest.approx(hi, abs=1e-12), f"Wilson upper end of {k}/{n}"


def test_printed_reading_fraction_interval():
    fr = fraction(73, 2000)
    assert round(100 * fr.lo, 1) == 2.9 and round(100 * fr.hi, 1) == 4.6, fr.text()


def test_decision_follows_the_interval():
    assert decide_probability(fraction(0, 5), 0.05) is None, "0/5: the interval reaches 0.43"
    assert decide_probability(fraction(0, 100), 0.05) == "holds", "0/100: upper end 0.037 < 0.05"
    assert decide_probability(fraction(40, 100), 0.05) == "does not hold"
    assert decide_probability(fraction(3, 100), 0.05) is None


def test_runs_to_decide_is_the_first_deciding_total():
    fr = fraction(0, 5)
    extra = runs_to_decide(fr, 0.05)
    assert extra is not None and extra > 0
    assert decide_probability(fraction(0, 5 + extra), 0.05) == "holds"
    assert decide_probability(fraction(0, 5 + extra - 1), 0.05) is None, "one run fewer does not decide it"
    assert runs_to_decide(fraction(0, 100), 0.05) == 0
