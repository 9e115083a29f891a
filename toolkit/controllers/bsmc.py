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

from ..funnel import PAPER_FUNNEL, Funnel
from ..model import RobotModel
from ..spec import joint, leaf
from ._adaptive import (
    RBF_LAW,
    S4,
    RBFSlidingMode,
    SigmaParams,
    rbf_advance,
    rbf_estimate,
    rbf_final,
    rbf_remember,
    rbf_sigma,
)
from .base import Law, col, step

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
SIGNALS = ("W_norm", "sigma_hat", "e", "xi", "s", "rho", "V", "F_hat")
UNITS = ("1", "1/s^2", "rad", "1", "1/s", "rad", "1/s^2", "rad/s^2")


class BSMC(RBFSlidingMode):
    name = "bsmc"
    variant_key = "reading"
    variants = ("printed", "consistent")
    signal_names = SIGNALS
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


_EF, _EFL, _ES, _ESL = (col(BSMCParams, k) for k in ("eta_f", "eta_f_leak", "eta_s", "eta_s_leak"))
_QS, _DQS, _MN = (col(BSMCParams, k) for k in ("rbf.q_scale", "rbf.dq_scale", "M_n"))
_C, _K, _VS = (col(BSMCParams, k) for k in ("c", "k", "varsigma"))


@step
def bsmc_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Eqs. 7, 9, 17, 27-29 per joint; variant 0 = printed (b = 2, d = 1), 1 = consistent."""
    n = q.shape[0]
    for i in range(n):  # the barrier is meaningless at |xi| >= 1: stop before the estimates move
        x = abs(e[i] / rho[i])
        if x >= 1.0:
            stop[0], stop[1] = i, x
            return 1  # STEP_STOP
    rbf_advance(st, n, t, p, _EF, _EFL, _ES, _ESL)
    rbf_estimate(st, n, q, dq, p[_QS * n], p[_DQS * n], sig, 7)
    b = 2.0 if variant == 0 else 1.0
    for i in range(n):
        c, vs = p[_C * n + i], p[_VS * n + i]
        xi = e[i] / rho[i]
        dxi = (de[i] - xi * drho[i]) / rho[i]
        s = c * xi + dxi
        theta = c * (de[i] - xi * drho[i])
        bar = 1.0 - xi * xi
        robust = rbf_sigma(st, n, i) * s / (bar * (abs(s) + vs))
        barrier = b * rho[i] * s * xi * dxi / bar
        u[i] = p[_MN * n + i] * (-sig[7, i] - p[_K * n + i] * rho[i] * s + ddqd[i] - theta - robust - barrier)
        rW = s / rho[i] if variant == 0 else s / (rho[i] * bar)
        rbf_remember(st, n, t, i, rW, s * s / (rho[i] * bar * (abs(s) + vs)))
        sig[2, i], sig[3, i], sig[4, i], sig[5, i] = e[i], xi, s, rho[i]
        sig[6, i] = 0.5 * s * s / bar  # V: the barrier part of eq. 24 [1/s^2]
    if want:
        rbf_final(st, n, sig)
    return 0  # STEP_TORQUE


LAW = Law(
    name="bsmc",
    params=BSMCParams,
    build=lambda robot, params, variant, funnel: BSMC(robot, params, variant, funnel),
    variant_key="reading",
    variants=BSMC.variants,
    signals=SIGNALS,
    signal_units=UNITS,
    finals=("W_norm", "sigma_hat"),
    summary="the paper's barrier-Lyapunov SMC (eqs. 27-29), readings printed / consistent",
    uses_funnel=True,
    start_inside=True,
    step=bsmc_step,
    **RBF_LAW,
)
