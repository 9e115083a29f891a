"""The proposed barrier-Lyapunov sliding-mode controller, BSMC (paper: eqs. 6-9, 27-29).

Per joint i, with e = q - q_d, xi = e / rho, s = c xi + xi' (eqs. 7, 9), Theta (eq. 17):

    u = M^ [ -W^T Phi - k rho s + q_d'' - Theta - sigma^ s / ((1 - xi^2)(|s| + varsigma))
             - b rho s xi xi' / (1 - xi^2) ]                                          (eq. 27)
    W^'     = Gamma ( s Phi / (rho d) - eta' W^ )                                     (eq. 28)
    sigma^' = eta_s ( s^2 / (rho (1 - xi^2)(|s| + varsigma)) - eta_s' sigma^ )         (eq. 29)

Two readings (PAPER.md §7):
* ``"printed"``: b = 2 (the factor 2 of eq. 26-27), d = 1 (eq. 28 as printed);
* ``"consistent"``: b = 1 and d = 1 - xi^2, which is what differentiating V of eq. 24 needs.
  Eq. 29 is kept: with sigma^ >= 0 its mismatch with the 1/(1 - xi^2) of eq. 27's sigma^ term
  only makes V' smaller (sigma^ s^2/(rho (1-xi^2)^2 (|s|+vs)) >= sigma^ s^2/(rho (1-xi^2)(|s|+vs))).

If |xi_i| >= 1 at a sample the barrier is meaningless: the controller raises
:class:`~toolkit.errors.ControllerStop` and the simulator stops the run there, recording when
and why (never a NaN or inf torque).
"""

from __future__ import annotations

import numpy as np

from ..errors import ControllerStop, InputError
from ..funnel import transform
from ..model import RobotModel
from ..scenario import PAPER_ADAPTIVE, PAPER_BSMC, AdaptiveGains, BSMCGains, plain
from ._adaptive import RBFSlidingMode, check_choice, check_positive

__all__ = ["BSMC"]


class BSMC(RBFSlidingMode):
    name = "bsmc"
    inertia_key = "M_hat"
    signal_names = ("e", "xi", "s", "rho", "W_norm", "sigma_hat", "F_hat")

    def __init__(
        self,
        robot: RobotModel,
        gains: BSMCGains = PAPER_BSMC,
        adaptive: AdaptiveGains = PAPER_ADAPTIVE,
        reading: str = "printed",
        M_hat=None,
    ):
        self.reading = check_choice("BSMC reading", reading, ("printed", "consistent"))
        self._setup(robot, gains, adaptive, M_hat)
        self.c, self.k, self.vs = plain(gains.c), plain(gains.k), plain(gains.varsigma)
        check_positive("BSMC", c=self.c, k=self.k, varsigma=self.vs)
        self.funnel = gains.funnel
        self.b = 2.0 if reading == "printed" else 1.0

    def check_initial(self, t0, q, q_des):
        """Refuse a start outside the funnel: |e_i(0)| < rho_i(0) is required (eq. 8)."""
        rho = self.funnel(t0)[0]
        e = np.asarray(q) - np.asarray(q_des)
        bad = np.abs(e) >= rho
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(
                f"initial error |e_{i + 1}(0)| = {abs(e[i]):.4g} rad is not inside the funnel "
                f"rho_{i + 1}(0) = {rho[i]:.4g} rad (eq. 8 needs |e(0)| < rho(0))"
            )

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        self.adaptive.advance(t)
        rho, drho, ddrho = self.funnel(t)
        e, de = q - q_des, dq - dq_des
        xi, dxi, s, theta, _ = transform(e, de, rho, drho, ddrho, self.c)
        if np.any(np.abs(xi) >= 1.0):
            i = int(np.argmax(np.abs(xi)))
            raise ControllerStop(
                f"|xi_{i + 1}| = {abs(xi[i]):.6g} reached 1 at t = {t:.6g} s: the error left the funnel |e| < rho"
            )
        phi, F_hat = self.adaptive.estimate(q, dq)
        bar = 1.0 - xi * xi
        sig = self.adaptive.state.sigma
        robust = sig * s / (bar * (np.abs(s) + self.vs))
        barrier = self.b * rho * s * xi * dxi / bar
        u = self.M_n * (-F_hat - self.k * rho * s + ddq_des - theta - robust - barrier)
        r_W = s / rho if self.reading == "printed" else s / (rho * bar)
        r_s = s * s / (rho * bar * (np.abs(s) + self.vs))
        self.adaptive.remember(t, phi, r_W, r_s)
        return u, {"e": e, "xi": xi, "s": s, "rho": rho, "F_hat": F_hat, **self.adaptive.signals()}

    def describe(self) -> dict:
        return self._describe(
            "eq. 27 (barrier term factor b = 2 printed / 1 consistent), eq. 28 (s Phi / rho printed, "
            "s Phi / (rho (1 - xi^2)) consistent), eq. 29",
            reading=self.reading,
            on_violation="stop the run when |xi_i| >= 1 at a sample (ControllerStop)",
        )
