"""Fractions with their counts and 95 % intervals, and the decision of a claim about a probability.

Every fraction the toolkit reports (P(leave the funnel), a share of runs, a share of samples) is a
:class:`Fraction`: its count k, its total n, the estimate k / n and a confidence interval from
``scipy.stats.binomtest(k, n).proportion_ci`` (Wilson's score interval by default; ``"exact"``:
Clopper-Pearson). A claim "p <= threshold" (or ">=") is decided only when the interval lies on one
side of the threshold; otherwise :func:`runs_to_decide` says how many more runs would decide it if
the estimate stayed where it is (the rule documented there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Fraction", "fraction", "decide_probability", "runs_to_decide", "CONFIDENCE"]

CONFIDENCE = 0.95  # choice: the level of every interval the toolkit shows


@dataclass(frozen=True)
class Fraction:
    """k of n [1]; p = k / n (NaN for n = 0); lo, hi: the interval at ``confidence`` [1]."""

    k: int
    n: int
    lo: float
    hi: float
    method: str = "wilson"
    confidence: float = CONFIDENCE

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else math.nan

    def as_dict(self) -> dict:
        return {
            "k": self.k,
            "n": self.n,
            "p": self.p,
            "ci": [self.lo, self.hi],
            "method": self.method,
            "confidence": self.confidence,
        }

    def text(self, digits: int = 3) -> str:
        """'k/n = p [lo, hi]' (the interval at the stated confidence)."""
        if self.n == 0:
            return "0/0 (no runs)"
        f = f"{{:.{digits}g}}"
        return f"{self.k}/{self.n} = {f.format(self.p)} [{f.format(self.lo)}, {f.format(self.hi)}]"


def fraction(k: int, n: int, method: str = "wilson", confidence: float = CONFIDENCE) -> Fraction:
    """The fraction k / n with its interval (scipy.stats.binomtest(k, n).proportion_ci(confidence,
    method)); n = 0 gives the whole [0, 1]."""
    k, n = int(k), int(n)
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"a fraction needs 0 <= k <= n, got k = {k}, n = {n}")
    if n == 0:
        return Fraction(0, 0, 0.0, 1.0, method, confidence)
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method=method)
    return Fraction(k, n, float(ci.low), float(ci.high), method, confidence)


def decide_probability(fr: Fraction, threshold: float, sense: str = "<=") -> str | None:
    """Decide "p <sense> threshold" from the interval: "holds" when the whole interval is on the
    claimed side, "does not hold" when it is wholly on the other side, None (undecided at this
    budget) when it straddles the threshold. sense: "<=" or ">=". A claim "p = 0" is "<= 0": it
    can hold only as far as k = 0 and the interval's upper end stays below a stated tolerance,
    so callers pass the tolerance as the threshold."""
    if sense not in ("<=", ">="):
        raise ValueError(f"sense must be '<=' or '>=', got {sense!r}")
    if fr.n == 0:
        return None
    if sense == "<=":
        if fr.hi <= threshold:
            return "holds"
        if fr.lo > threshold:
            return "does not hold"
    else:
        if fr.lo >= threshold:
            return "holds"
        if fr.hi < threshold:
            return "does not hold"
    return None


def runs_to_decide(fr: Fraction, threshold: float, sense: str = "<=", limit: int = 10**7) -> int | None:
    """The smallest total n' >= n at which the same estimate (k' = round(p n'), p = k / n; for
    k = 0, k' = 0) would give an interval wholly on one side of ``threshold``: the runs still
    needed are n' - n. Doubling search then bisection over n' up to ``limit``; None if even
    ``limit`` runs would not decide it (the estimate sits on the threshold). 0 if already decided."""
    if decide_probability(fr, threshold, sense) is not None:
        return 0
    if fr.n == 0:
        return None
    p = fr.k / fr.n

    def decided(m: int) -> bool:
        return decide_probability(fraction(round(p * m), m, fr.method, fr.confidence), threshold, sense) is not None

    hi = fr.n
    while not decided(hi):
        if hi >= limit:
            return None
        hi = min(limit, 2 * hi)
    lo = max(fr.n, hi // 2)
    while lo < hi:
        mid = (lo + hi) // 2
        if decided(mid):
            hi = mid
        else:
            lo = mid + 1
    return hi - fr.n
