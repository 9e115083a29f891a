"""Shared by the claim declarations (toolkit.claims_registry): the thresholds declared once, the
domains' words, and the helper that declares a claim."""

from __future__ import annotations

from .claims import Bound, Claim

SKEW_TOL = 1e-9  # kg m^2/s: max |N + N^T| counted as skew-symmetric (choice: float64 round-off level)
P_TOL = 0.05  # 1: a probability claim "rarely leaves" means P(leave) <= 5 % (choice)
RATIO_TOL = 1.25  # 1: one gear ratio fits several laws when max N / min N <= 1.25 (choice)
DROOP_GAP = 0.25  # 1: the static balance of eq. 39 matches the mean error within 25 % of it (choice)
SAMPLE_SHARE = 0.99  # 1: an inequality holds along a sampled run at >= 99 % of its samples, by the interval (choice)
RESIDUAL_TOL = 0.05  # 1: eqs. 13-15's residual is small when eps_RMS <= 5 % of F_Lambda's RMS (choice)
WIN = "over 2-10 s (the last 80 % of the run: after the funnel's transient)"
PAPER_RUN = "the paper's start q(0) = (-0.05, 0.05) rad, Section 4's gains"
NOMINAL = "nominal plant (Table 1, friction x 1, 1 ms), controller at the nominal model M_n"

_C = []


def _claim(key, statement, where, quantifier, domain, evidence, rule, example, show=()):
    _C.append(Claim(key, statement, where, quantifier, domain, evidence, rule, tuple(show), example))


def _cases(**cases):
    return {"cases": {k.replace("_", " "): v for k, v in cases.items()}}


_xi1 = Bound("max_abs_xi", "<", 1.0, "max |ξ|", why="the funnel |e| < ρ")
