"""Conventional decentralized SMC with RBF compensation (paper: eq. 35), surface s = e' + c e
(eq. 10), for comparison with BSMC.

    u = M_n [ -W^T Phi - k s - c e' + q_d'' - sigma^ s / (|s| + varsigma) ]
    W^' = Gamma (s Phi - eta' W^),   sigma^' = eta_s (s^2 / (|s| + varsigma) - eta_s' sigma^)

Reading (toolkit/PAPER.md §8): eq. 35 prints -c_i s_i and no -c e' term; with q'' = F_u + M^-1 u the
term -c e' is what makes s' = -k s - ... (it is BSMC's Theta), so it is included here; the RBF's
inputs (q_i, q_i') could not learn it. The adaptive laws are eqs. 28-29 with rho = 1 and
1 - xi^2 = 1 ("the same adaptive laws").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..funnel import Funnel
from ..model import RobotModel
from ..spec import joint, leaf
from ._adaptive import (
    RBF_LAW,
    RBFSlidingMode,
    SigmaParams,
    rbf_advance,
    rbf_estimate,
    rbf_final,
    rbf_remember,
    rbf_sigma,
)
from .base import Law, col, step

__all__ = ["SMC", "SMCParams", "PAPER_SMC", "LAW"]

_SAME = "choice: not in the paper; equal to BSMC's {} so that SMC and BSMC differ only by the error transformation"


@dataclass(frozen=True)
class SMCParams(SigmaParams):
    """Conventional SMC of eq. 35 with the surface s = e' + c e of eq. 10. c: slope [1/s];
    k: reaching gain [1/s]; varsigma: boundary layer of the sigma^ term [rad/s]."""

    c: tuple = leaf(
        joint((70.0, 50.0), "1/s", _SAME.format("c_i1 (surface slope)")),
        "1/s",
        check="positive",
        doc="surface slope of eq. 10",
    )
    k: tuple = leaf(
        joint(2.0, "1/s", _SAME.format("c_i2 (reaching gain; -k rho s_BSMC = -k s_SMC since s_SMC ~ rho s_BSMC)")),
        "1/s",
        check="positive",
        doc="reaching gain of -k s",
    )
    varsigma: tuple = leaf(
        joint(
            0.05,
            "rad/s",
            "choice: BSMC's earlier varsigma (10 1/s) scaled by rho_ss (s_SMC ~ rho s_BSMC): 10 * 0.005; "
            "not swept (BSMC's is now 5 1/s by analyses/audit_gains.py's criterion)",
        ),
        "rad/s",
        check="positive",
        doc="boundary layer of the sigma^ term",
    )


PAPER_SMC = SMCParams()
SIGNALS = ("W_norm", "sigma_hat", "e", "s", "F_hat")


class SMC(RBFSlidingMode):
    name = "smc"
    variant_key = "form"
    variants = ("consistent", "printed")
    signal_names = SIGNALS
    law = (
        "eq. 35 (form 'consistent': with -c e' added, toolkit/PAPER.md §8; 'printed': without), surface eq. 10, "
        "laws eqs. 28-29 with rho = 1"
    )

    def __init__(
        self, robot: RobotModel, params: SMCParams = PAPER_SMC, form: str = "consistent", funnel: Funnel | None = None
    ):
        self._setup(robot, params, form, self.variants)
        self.form = self.variant


_EF, _EFL, _ES, _ESL = (col(SMCParams, k) for k in ("eta_f", "eta_f_leak", "eta_s", "eta_s_leak"))
_QS, _DQS, _MN = (col(SMCParams, k) for k in ("rbf.q_scale", "rbf.dq_scale", "M_n"))
_C, _K, _VS = (col(SMCParams, k) for k in ("c", "k", "varsigma"))


@step
def smc_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Eq. 35 with the surface of eq. 10; variant 0 = consistent (with -c e'), 1 = printed."""
    n = q.shape[0]
    rbf_advance(st, n, t, p, _EF, _EFL, _ES, _ESL)
    rbf_estimate(st, n, q, dq, p[_QS * n], p[_DQS * n], sig, 4)
    ce = 1.0 if variant == 0 else 0.0
    for i in range(n):
        c, vs = p[_C * n + i], p[_VS * n + i]
        s = de[i] + c * e[i]
        sg = rbf_sigma(st, n, i)
        u[i] = p[_MN * n + i] * (-sig[4, i] - p[_K * n + i] * s - ce * c * de[i] + ddqd[i] - sg * s / (abs(s) + vs))
        rbf_remember(st, n, t, i, s, s * s / (abs(s) + vs))
        sig[2, i], sig[3, i] = e[i], s
    if want:
        rbf_final(st, n, sig)
    return 0  # STEP_TORQUE


LAW = Law(
    name="smc",
    params=SMCParams,
    build=lambda robot, params, variant, funnel: SMC(robot, params, variant),
    variant_key="form",
    variants=SMC.variants,
    signals=SIGNALS,
    signal_units=("1", "rad/s^2", "rad", "rad/s", "rad/s^2"),
    finals=("W_norm", "sigma_hat"),
    summary="conventional SMC with RBF compensation (eq. 35), forms consistent / printed",
    step=smc_step,
    **RBF_LAW,
)
