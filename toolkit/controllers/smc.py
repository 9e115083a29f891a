"""Conventional decentralized SMC with RBF compensation (paper: eq. 37), surface s = e' + c e
(eq. 10), for comparison with BSMC.

    u = M_n [ -W^T Phi - k s - c e' + q_d'' - sigma^ s / (|s| + varsigma) ]
    W^' = Gamma (s Phi - eta' W^),   sigma^' = eta_s (s^2 / (|s| + varsigma) - eta_s' sigma^)

Reading (PAPER.md §8): eq. 37 prints -c_i s_i and no -c e' term; with q'' = F_u + M^-1 u the
term -c e' is what makes s' = -k s - ... (it is BSMC's Theta), so it is included here; the RBF's
inputs (q_i, q_i') could not learn it. The adaptive laws are eqs. 28-29 with rho = 1 and
1 - xi^2 = 1 ("the same adaptive laws").
"""

from __future__ import annotations

import numpy as np

from ..model import RobotModel
from ..scenario import PAPER_ADAPTIVE, PAPER_SMC, AdaptiveGains, SMCGains, plain
from ._adaptive import RBFSlidingMode, check_choice, check_positive

__all__ = ["SMC"]


class SMC(RBFSlidingMode):
    name = "smc"
    signal_names = ("e", "s", "W_norm", "sigma_hat", "F_hat")

    def __init__(
        self,
        robot: RobotModel,
        gains: SMCGains = PAPER_SMC,
        adaptive: AdaptiveGains = PAPER_ADAPTIVE,
        form: str = "consistent",
    ):
        self.form = check_choice("SMC form", form, ("consistent", "printed"))
        self._ce = 1.0 if form == "consistent" else 0.0
        self._setup(robot, gains, adaptive)
        self.c, self.k, self.vs = plain(gains.c), plain(gains.k), plain(gains.varsigma)
        check_positive("SMC", c=self.c, k=self.k, varsigma=self.vs)

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        self.adaptive.advance(t)
        e, de = q - q_des, dq - dq_des
        s = de + self.c * e
        phi, F_hat = self.adaptive.estimate(q, dq)
        sig = self.adaptive.state.sigma
        u = self.M_n * (-F_hat - self.k * s - self._ce * self.c * de + ddq_des - sig * s / (np.abs(s) + self.vs))
        self.adaptive.remember(t, phi, s, s * s / (np.abs(s) + self.vs))
        return u, {"e": e, "s": s, "F_hat": F_hat, **self.adaptive.signals()}

    def describe(self) -> dict:
        return self._describe(
            "eq. 37 (form 'consistent': with -c e' added, PAPER.md §8; 'printed': without), surface eq. 10, "
            "laws eqs. 28-29 with rho = 1",
            form=self.form,
        )
