"""Continuous finite-time terminal SMC with RBF compensation (paper: eqs. 36-39), in a
sign-consistent form (PAPER.md §8).

    S = e + beta sig(e')^gamma,   1 < gamma < 2                                (eq. 36)
    reaching law S' = -K1 S - K2 sig(S)^zeta,   0 < zeta < 1                   (eq. 38; printed sig(e)^zeta)
    u = M_n [ q_d'' - W^T Phi - (beta gamma)^-1 sig(e')^(2 - gamma) - K1 S - K2 sig(S)^zeta ]   (eq. 39, signs fixed)
    W^' = Gamma (S Phi - eta' W^)   (the same adaptive law; no sigma^ term in eq. 39)

With q'' = F_u + M^-1 u (eq. 5) this is the law whose sign realises the reaching law (up to
the factor 1/(beta gamma |e'|^(gamma-1)) on the reaching terms, which eq. 39 also drops);
eq. 39 as printed adds W^T Phi and subtracts q_d'', i.e. the opposite sign.
sig(x)^a = |x|^a sign(x).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model import RobotModel
from ..scenario import PAPER_ADAPTIVE, PAPER_FTSMC, AdaptiveGains, FTSMCGains, plain
from ._adaptive import RBFSlidingMode, check_choice, check_positive

__all__ = ["FTSMC"]


def sig(x, a):
    """|x|^a sign(x)."""
    return np.abs(x) ** a * np.sign(x)


class FTSMC(RBFSlidingMode):
    name = "ftsmc"
    signal_names = ("e", "s", "W_norm", "sigma_hat", "F_hat")

    def __init__(
        self,
        robot: RobotModel,
        gains: FTSMCGains = PAPER_FTSMC,
        adaptive: AdaptiveGains = PAPER_ADAPTIVE,
        form: str = "consistent",
    ):
        self.form = check_choice("FTSMC form", form, ("consistent", "printed"))
        self._setup(robot, gains, adaptive)
        self.beta, self.gamma = plain(gains.beta), plain(gains.gamma)
        self.K1, self.K2, self.zeta = plain(gains.K1), plain(gains.K2), plain(gains.zeta)
        check_positive("FTSMC", beta=self.beta, K1=self.K1, K2=self.K2)
        if np.any(self.gamma <= 1) or np.any(self.gamma >= 2):
            raise InputError(f"FTSMC gamma must lie in (1, 2), got {self.gamma.tolist()}")
        if np.any(self.zeta <= 0) or np.any(self.zeta >= 1):
            raise InputError(f"FTSMC zeta must lie in (0, 1), got {self.zeta.tolist()}")

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        self.adaptive.advance(t)
        e, de = q - q_des, dq - dq_des
        S = e + self.beta * sig(de, self.gamma)
        phi, F_hat = self.adaptive.estimate(q, dq)
        terms = sig(de, 2 - self.gamma) / (self.beta * self.gamma) + self.K1 * S + self.K2 * sig(S, self.zeta)
        if self.form == "consistent":
            u = self.M_n * (ddq_des - F_hat - terms)
        else:  # eq. 39 as printed: u = W^T Phi - M_n [q_d'' + ...]
            u = F_hat - self.M_n * (ddq_des + terms)
        self.adaptive.remember(t, phi, S, np.zeros_like(S))
        return u, {"e": e, "s": S, "F_hat": F_hat, **self.adaptive.signals()}

    def describe(self) -> dict:
        return self._describe(
            "eqs. 36, 39 (form 'consistent': signs fixed, PAPER.md §8; 'printed': as printed); "
            "W^' = Gamma (S Phi - eta' W^)",
            form=self.form,
        )
