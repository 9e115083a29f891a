"""The paper's experiment (Section 4) as data: every number with its provenance.

Reading of the garbled gain list (PAPER.md §9): first index = joint; c_i1 is the surface slope
c_i of eq. 9, c_i2 the reaching gain of the -c_i rho_i s_i term of eq. 27; eta_f, eta_f' the W^
gains of eq. 28; eta_rho, eta_rho' (the paper's names) the sigma^ gains of eq. 29.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .funnel import PAPER_FUNNEL, Funnel
from .params import Param
from .rbf import RBFDesign

__all__ = [
    "AdaptiveGains",
    "PAPER_ADAPTIVE",
    "BSMCGains",
    "PAPER_BSMC",
    "SMCGains",
    "PAPER_SMC",
    "FTSMCGains",
    "PAPER_FTSMC",
    "plain",
    "describe_params",
]

_S4 = "reading: gains of Section 4 (PAPER.md §9)"


def _p(values, unit, source):
    return tuple(Param(float(v), unit, source) for v in values)


def plain(params) -> np.ndarray:
    """Values of a tuple of Param as an array."""
    return np.array([float(p) for p in params])


def describe_params(obj) -> dict:
    """{field: {"value": [..], "unit", "source"}} of a dataclass whose fields are tuples of Param."""
    out = {}
    for name in obj.__dataclass_fields__:
        v = getattr(obj, name)
        if isinstance(v, tuple) and v and isinstance(v[0], Param):
            out[name] = {"value": [p.value for p in v], "unit": v[0].unit, "source": v[0].source}
        elif hasattr(v, "as_dict"):
            out[name] = v.as_dict()
        else:
            out[name] = v
    return out


@dataclass(frozen=True)
class AdaptiveGains:
    """eta_f: Gamma_f = diag(eta_f) of eq. 28 [-]; eta_f_leak: eta'_f [-]; eta_s, eta_s_leak:
    eta_sigma, eta'_sigma of eq. 29 [-]; design: the RBF networks."""

    eta_f: tuple[Param, ...]
    eta_f_leak: tuple[Param, ...]
    eta_s: tuple[Param, ...]
    eta_s_leak: tuple[Param, ...]
    design: RBFDesign = field(default_factory=RBFDesign)


PAPER_ADAPTIVE = AdaptiveGains(
    eta_f=_p((1.0, 1.0), "1", f"{_S4}: eta_f12 = eta_f22 = 1"),
    eta_f_leak=_p((0.01, 0.1), "1", f"{_S4}: eta'_f12 = 0.01, eta'_f22 = 0.1"),
    eta_s=_p((0.1, 0.1), "1", f"{_S4}: eta_rho12 = eta_rho22 = 0.1"),
    eta_s_leak=_p((0.001, 0.001), "1", f"{_S4}: eta'_rho12 = eta'_rho22 = 0.001"),
)


@dataclass(frozen=True)
class BSMCGains:
    """c: surface slope of eq. 9 [1/s]; k: reaching gain of the -k rho s term of eq. 27 [1/s];
    varsigma: boundary layer of the sigma^ term [1/s]; funnel: rho(t) of eq. 8."""

    c: tuple[Param, ...]
    k: tuple[Param, ...]
    varsigma: tuple[Param, ...]
    funnel: Funnel = PAPER_FUNNEL


PAPER_BSMC = BSMCGains(
    c=_p((70.0, 50.0), "1/s", f"{_S4}: c11 = 70, c21 = 50"),
    k=_p((2.0, 2.0), "1/s", f"{_S4}: c12 = c22 = 2"),
    varsigma=_p(
        (10.0, 10.0),
        "1/s",
        "choice: not in the paper; rule: the linear-region gain of the sigma^ term, "
        "sigma^ / (rho_ss varsigma), times the 1 ms period at most 0.1 for sigma^ ~ 5 rad/s^2 (the level "
        "it settles at): varsigma = 10 * 5 * 1e-3 / 0.005 = 10; max |xi| against varsigma: results/audit/",
    ),
)


@dataclass(frozen=True)
class SMCGains:
    """Conventional SMC of eq. 37 with the surface s = e' + c e of eq. 10. c: slope [1/s];
    k: reaching gain [1/s]; varsigma: boundary layer of the sigma^ term [rad/s]."""

    c: tuple[Param, ...]
    k: tuple[Param, ...]
    varsigma: tuple[Param, ...]


_SAME = "choice: not in the paper; equal to BSMC's {} so that SMC and BSMC differ only by the error transformation"
PAPER_SMC = SMCGains(
    c=_p((70.0, 50.0), "1/s", _SAME.format("c_i1 (surface slope)")),
    k=_p((2.0, 2.0), "1/s", _SAME.format("c_i2 (reaching gain; -k rho s_BSMC = -k s_SMC since s_SMC ~ rho s_BSMC)")),
    varsigma=_p((0.05, 0.05), "rad/s", "choice: BSMC's varsigma scaled by rho_ss (s_SMC ~ rho s_BSMC): 10 * 0.005"),
)


@dataclass(frozen=True)
class FTSMCGains:
    """Continuous finite-time terminal SMC of eqs. 36-39: S = e + beta sig(e')^gamma, reaching
    law S' = -K1 S - K2 sig(S)^zeta. beta [s^gamma rad^(1-gamma)]; gamma, zeta [-]; K1 [1/s^2];
    K2 [rad^(1-zeta)/s^2]."""

    beta: tuple[Param, ...]
    gamma: tuple[Param, ...]
    K1: tuple[Param, ...]
    K2: tuple[Param, ...]
    zeta: tuple[Param, ...]


def _ftsmc_defaults() -> FTSMCGains:
    c = np.array([70.0, 50.0])  # BSMC's slopes
    k = np.array([2.0, 2.0])  # BSMC's reaching gains
    e_star = 0.005  # rho_ss of eq. 41 [rad]
    gamma, zeta = 1.5, 0.5
    beta = e_star ** (1 - gamma) / c**gamma
    K1 = k * c
    K2 = K1 * e_star ** (1 - zeta)
    rule = "choice: not in the paper; "
    return FTSMCGains(
        beta=_p(
            beta,
            "s^gamma rad^(1-gamma)",
            rule + "S = 0 gives e' = -c e (BSMC's c_i1) at |e| = rho_ss = 5 mrad: beta = rho_ss^(1-gamma) / c^gamma",
        ),
        gamma=_p((gamma, gamma), "1", rule + "the middle of 1 < gamma < 2"),
        K1=_p(K1, "1/s^2", rule + "K1 = k c, the stiffness -k s - c e' gives SMC (k = c_i2, c = c_i1)"),
        K2=_p(K2, "rad^(1-zeta)/s^2", rule + "K2 sig(S)^zeta = K1 S at |S| = rho_ss: K2 = K1 rho_ss^(1-zeta)"),
        zeta=_p((zeta, zeta), "1", rule + "the middle of 0 < zeta < 1"),
    )


PAPER_FTSMC = _ftsmc_defaults()
