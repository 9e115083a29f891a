"""Continuous finite-time terminal SMC with RBF compensation (paper: eqs. 36-39), in a
sign-consistent form (toolkit/PAPER.md §8).

    S = e + beta sig(e')^gamma,   1 < gamma < 2                                (eq. 36)
    reaching law S' = -K1 S - K2 sig(S)^zeta,   0 < zeta < 1                   (eq. 37; printed sig(e)^zeta)
    u = M_n [ q_d'' - W^T Phi - (beta gamma)^-1 sig(e')^(2 - gamma) - K1 S - K2 sig(S)^zeta ]   (eq. 39, signs fixed)
    W^' = Gamma (S Phi - eta' W^)   (the same adaptive law; no sigma^ term in eq. 39)

With q'' = F_u + M^-1 u (eq. 5) this is the law whose sign realises the reaching law (up to
the factor 1/(beta gamma |e'|^(gamma-1)) on the reaching terms, which eq. 39 also drops);
eq. 39 as printed adds W^T Phi and subtracts q_d'', i.e. the opposite sign.
sig(x)^a = |x|^a sign(x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..funnel import Funnel
from ..model import RobotModel
from ..physics import sig as sgn_pow
from ..spec import leaf, plain
from ._adaptive import (
    RBF_LAW,
    RBFParams,
    RBFSlidingMode,
    rbf_advance,
    rbf_estimate,
    rbf_final_w,
    rbf_remember,
)
from ._ftsmc_gains import FTSMC_GAINS as _D  # the gain rule, shared with eq. 38's law
from .base import Law, col, step

__all__ = ["FTSMC", "FTSMCParams", "PAPER_FTSMC", "LAW", "sig"]


def sig(x, a):
    """|x|^a sign(x)."""
    return np.abs(x) ** a * np.sign(x)


@dataclass(frozen=True)
class FTSMCParams(RBFParams):
    """Continuous finite-time terminal SMC of eqs. 36-39: S = e + beta sig(e')^gamma, reaching
    law S' = -K1 S - K2 sig(S)^zeta. beta [s^gamma rad^(1-gamma)]; gamma, zeta [1]; K1 [1/s^2];
    K2 [rad^(1-zeta)/s^2]. The W^ law of eq. 28 (no sigma^ term in eq. 39)."""

    beta: tuple = leaf(_D["beta"], "s^gamma rad^(1-gamma)", check="positive", doc="beta of eq. 36")
    gamma: tuple = leaf(_D["gamma"], "1", check="open12", doc="gamma of eq. 36, 1 < gamma < 2")
    K1: tuple = leaf(_D["K1"], "1/s^2", check="positive", doc="K1 of the reaching law eq. 37")
    K2: tuple = leaf(_D["K2"], "rad^(1-zeta)/s^2", check="positive", doc="K2 of the reaching law eq. 37")
    zeta: tuple = leaf(_D["zeta"], "1", check="open01", doc="zeta of eq. 37, 0 < zeta < 1")


PAPER_FTSMC = FTSMCParams()
SIGNALS = ("W_norm", "e", "s", "F_hat")


class FTSMC(RBFSlidingMode):
    name = "ftsmc"
    variant_key = "form"
    variants = ("consistent", "printed")
    signal_names = SIGNALS
    law = (
        "eqs. 36, 39 (form 'consistent': signs fixed, toolkit/PAPER.md §8; 'printed': as printed); "
        "W^' = Gamma (S Phi - eta' W^)"
    )

    def __init__(
        self,
        robot: RobotModel,
        params: FTSMCParams = PAPER_FTSMC,
        form: str = "consistent",
        funnel: Funnel | None = None,
    ):
        self._setup(robot, params, form, self.variants)
        self.form = self.variant
        self.beta, self.gamma = np.array(plain(params.beta)), np.array(plain(params.gamma))
        self.K1, self.K2, self.zeta = (np.array(plain(x)) for x in (params.K1, params.K2, params.zeta))
        if np.any(self.gamma <= 1) or np.any(self.gamma >= 2):
            raise InputError(f"FTSMC gamma must lie in (1, 2), got {self.gamma.tolist()}")
        if np.any(self.zeta <= 0) or np.any(self.zeta >= 1):
            raise InputError(f"FTSMC zeta must lie in (0, 1), got {self.zeta.tolist()}")


_EF, _EFL, _QS, _DQS, _MN = (col(FTSMCParams, k) for k in ("eta_f", "eta_f_leak", "rbf.q_scale", "rbf.dq_scale", "M_n"))
_BE, _GA, _K1, _K2, _ZE = (col(FTSMCParams, k) for k in ("beta", "gamma", "K1", "K2", "zeta"))


@step
def ftsmc_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Eqs. 36-39; variant 0 = consistent (signs fixed), 1 = printed. No sigma^ (eq. 39)."""
    n = q.shape[0]
    rbf_advance(st, n, t, p, _EF, _EFL, -1, -1)
    rbf_estimate(st, n, q, dq, p[_QS * n], p[_DQS * n], sig, 3)
    for i in range(n):
        be, ga = p[_BE * n + i], p[_GA * n + i]
        S = e[i] + be * sgn_pow(de[i], ga)
        terms = sgn_pow(de[i], 2.0 - ga) / (be * ga) + p[_K1 * n + i] * S + p[_K2 * n + i] * sgn_pow(S, p[_ZE * n + i])
        if variant == 0:
            u[i] = p[_MN * n + i] * (ddqd[i] - sig[3, i] - terms)
        else:  # eq. 39 as printed: u = W^T Phi - M_n [q_d'' + ...]
            u[i] = sig[3, i] - p[_MN * n + i] * (ddqd[i] + terms)
        rbf_remember(st, n, t, i, S, 0.0)
        sig[1, i], sig[2, i] = e[i], S
    if want:
        rbf_final_w(st, n, sig)
    return 0  # STEP_TORQUE


LAW = Law(
    name="ftsmc",
    params=FTSMCParams,
    build=lambda robot, params, variant, funnel: FTSMC(robot, params, variant),
    variant_key="form",
    variants=FTSMC.variants,
    signals=SIGNALS,
    signal_units=("1", "rad", "rad", "rad/s^2"),
    finals=("W_norm",),
    summary="continuous finite-time terminal SMC with RBF (eqs. 36-39), forms consistent / printed",
    step=ftsmc_step,
    **(RBF_LAW | {"final": rbf_final_w}),
)
