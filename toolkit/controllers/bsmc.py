"""The proposed barrier-Lyapunov sliding-mode controller, BSMC (paper: eqs. 6-9, 27-29).

Per joint i, with e = q - q_d, xi = e / rho, s = c xi + xi' (eqs. 7, 9), Theta (eq. 17):

    u = M^ [ -W^T Phi - k rho s + q_d'' - Theta - sigma^ s / ((1 - xi^2)(|s| + varsigma))
             - b rho s xi xi' / (1 - xi^2) ]                                          (eq. 27)
    W^'     = Gamma ( s Phi / (rho d) - eta' W^ )                                     (eq. 28)
    sigma^' = eta_s ( s^2 / (rho (1 - xi^2)(|s| + varsigma)) - eta_s' sigma^ )         (eq. 29)

Two readings (toolkit/PAPER.md §7):
* ``"printed"``: b = 2 (the factor 2 of eq. 26-27), d = 1 (eq. 28 as printed);
* ``"consistent"``: b = 1 and d = 1 - xi^2, which is what differentiating V of eq. 24 needs.
  Eq. 29 is kept: with sigma^ >= 0 its mismatch with the 1/(1 - xi^2) of eq. 27's sigma^ term
  only makes V' smaller (sigma^ s^2/(rho (1-xi^2)^2 (|s|+vs)) >= sigma^ s^2/(rho (1-xi^2)(|s|+vs))).

Recorded signal ``V`` [1/s^2]: the barrier part of eq. 24 at each sample,
V_s,i = 1/2 s_i^2 / (1 - xi_i^2); the W~ and sigma~ parts of eq. 24 need the unknown W*, sigma*
(:mod:`toolkit.theory` adds them for a least-squares W*).

If |xi_i| >= 1 at a sample the barrier is meaningless: the controller raises
:class:`~toolkit.errors.ControllerStop` and the simulator stops the run there, recording when
and why (never a NaN or inf torque).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ControllerStop
from ..funnel import PAPER_FUNNEL, Funnel, check_start_inside, transform
from ..model import RobotModel
from ..spec import joint, leaf, plain
from ._adaptive import S4, RBFSlidingMode, SigmaParams
from .base import Law

__all__ = ["BSMC", "BSMCParams", "PAPER_BSMC", "LAW"]


@dataclass(frozen=True)
class BSMCParams(SigmaParams):
    """c: surface slope of eq. 9 [1/s]; k: reaching gain of the -k rho s term of eq. 27 [1/s];
    varsigma: boundary layer of the sigma^ term [1/s]; plus the adaptive gains (eqs. 28-29)."""

    c: tuple = leaf(
        joint((70.0, 50.0), "1/s", f"{S4}: c11 = 70, c21 = 50"),
        "1/s",
        check="positive",
        doc="surface slope c_i of eq. 9",
    )
    k: tuple = leaf(
        joint(2.0, "1/s", f"{S4}: c12 = c22 = 2"), "1/s", check="positive", doc="reaching gain of -k rho s in eq. 27"
    )
    varsigma: tuple = leaf(
        joint(
            5.0,
            "1/s",
            "choice: not in the paper; criterion (analyses/audit_gains.py): of a sweep 0.3-100 1/s on the paper's "
            "scenario (reading printed, 10 s), the smallest TV(u) over 2-10 s among runs that complete with "
            "max |xi| (t >= 1 s) <= 0.5 and whose next smaller sweep value also does; results/audit/varsigma.csv",
        ),
        "1/s",
        check="positive",
        doc="boundary layer of the sigma^ term of eq. 27",
    )


PAPER_BSMC = BSMCParams()


class BSMC(RBFSlidingMode):
    name = "bsmc"
    variant_key = "reading"
    variants = ("printed", "consistent")
    signal_names = ("e", "xi", "s", "rho", "V", "W_norm", "sigma_hat", "F_hat")
    law = (
        "eq. 27 (barrier term factor b = 2 printed / 1 consistent), eq. 28 (s Phi / rho printed, "
        "s Phi / (rho (1 - xi^2)) consistent), eq. 29; stops the run when |xi_i| >= 1 at a sample"
    )

    def __init__(
        self,
        robot: RobotModel,
        params: BSMCParams = PAPER_BSMC,
        reading: str = "printed",
        funnel: Funnel = PAPER_FUNNEL,
    ):
        self._setup(robot, params, reading, self.variants)
        self.reading = self.variant
        self.c, self.k, self.vs = (np.array(plain(x)) for x in (params.c, params.k, params.varsigma))
        self.funnel = funnel
        self.b = 2.0 if reading == "printed" else 1.0

    def check_initial(self, t0, q, q_des):
        """Refuse a start outside the funnel: |e_i(0)| < rho_i(0) is required (eq. 8)."""
        check_start_inside(self.funnel, t0, q, q_des)

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        self.adaptive.advance(t)
        rho, drho, ddrho = self.funnel(t)
        e, de = q - q_des, dq - dq_des
        xi, dxi, s, theta, _ = transform(e, de, rho, drho, ddrho, self.c, lam=False)
        if (np.abs(xi) >= 1.0).any():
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
        V = 0.5 * s * s / bar  # the barrier part of eq. 24 [1/s^2]
        return u, {"e": e, "xi": xi, "s": s, "rho": rho, "V": V, "F_hat": F_hat, **self.adaptive.signals()}


LAW = Law(
    name="bsmc",
    params=BSMCParams,
    build=lambda robot, params, variant, funnel: BSMC(robot, params, variant, funnel),
    variant_key="reading",
    variants=BSMC.variants,
    signals=BSMC.signal_names,
    summary="the paper's barrier-Lyapunov SMC (eqs. 27-29), readings printed / consistent",
    uses_funnel=True,
)
