"""Log-type barrier Lyapunov backstepping on the paper's funnel: the controller that Remark 1
contrasts with the paper's BLF (eq. 25, V = log(k_b^2 / (k_b^2 - e^2)), reference [13]: Tee, Ge &
Tay 2009; with a time-varying bound, reference [16]: Tee, Ren & Ge 2011), made decentralized per
joint with the paper's funnel k_b = rho_i(t) (eq. 41) and the same RBF estimate of the unknown
dynamics as BSMC (eqs. 11-15, 28-29).

Derivation (per joint i; the index dropped). Plant of eq. 5 with the nominal inertia M_n:
q'' = F + u / M_n, where F = F_u + (M_i^-1 - M_n^-1) u lumps what the model does not give.
Errors z1 = e = q - q_d, z2 = e' - alpha, with the virtual rate alpha below; D = rho^2 - z1^2 > 0
while |e| < rho; r = rho'/rho.

1. Barrier. V1 = 1/2 log(rho^2 / D). Differentiating,
   V1' = z1 (z1' - r z1) / D.
   With z1' = z2 + alpha and the virtual control (Tee, Ren & Ge's time-varying gain)
   alpha = -(k1 + kappa) z1,   kappa = sqrt(r^2 + beta),   beta > 0,
   V1' = -(k1 + kappa + r) z1^2 / D + z1 z2 / D <= -k1 z1^2 / D + z1 z2 / D,
   because kappa >= |r| (the shrinking bound's r = rho'/rho < 0 is what the kappa handles).
   alpha' = -kappa' z1 - (k1 + kappa) e',  kappa' = r r' / kappa,  r' = (rho'' rho - rho'^2) / rho^2:
   computable from measured e, e' and the funnel.
2. Rate error. z2' = q'' - q_d'' - alpha' = F + u / M_n - q_d'' - alpha'. The control
   u = M_n [ q_d'' + alpha' - W^T Phi - k2 z2 - z1 / D - sigma^ z2 / (|z2| + varsigma) ]
   gives z2' = (F - W^T Phi) - k2 z2 - z1 / D - sigma^ z2 / (|z2| + varsigma); the z1/D term cancels
   the cross term of V1'.
3. Adaptation, with F = W*^T Phi + eps, |eps| <= sigma*, W~ = W* - W^, sigma~ = sigma* - sigma^ and
   V = V1 + 1/2 z2^2 + 1/2 W~^T Gamma^-1 W~ + sigma~^2 / (2 eta_s):
   W^'     = Gamma (z2 Phi - eta' W^)                                  (the form of eq. 28)
   sigma^' = eta_s (z2^2 / (|z2| + varsigma) - eta_s' sigma^)           (the form of eq. 29)
   cancel the W~ and sigma~ cross terms, and with |z2| sigma* - sigma* z2^2/(|z2| + varsigma) <= sigma* varsigma,
   V' <= -k1 z1^2 / D - k2 z2^2 - eta'/2 |W~|^2 - eta_s'/2 sigma~^2
         + [sigma* varsigma + eta'/2 |W*|^2 + eta_s'/2 sigma*^2].
   V' needs: D > 0 at the start (|e(0)| < rho(0), eq. 8) and the bounded residual of the network;
   V bounded then keeps D > 0, i.e. |e| < rho, for all t (continuous time).
4. Known model (``estimate = "exact"``, the oracle of the tests): F is not estimated; the joint
   accelerations q'' = q_d'' + alpha' - k2 z2 - z1 / D are turned into torques by Pinocchio's RNEA
   (exact for a frictionless plant at the sample instants), so that right after each sample
   V' = -(k1 + kappa + r) z1^2 / D - k2 z2^2 <= -k1 z1^2 / D - k2 z2^2, with V = V1 + 1/2 z2^2.

Recorded: e, xi = e / rho, z2, rho, V (= V1 + 1/2 z2^2 [1]), and with the network W_norm, sigma_hat,
F_hat. As BSMC, the run stops at a sample where |e| >= rho (the barrier is undefined there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..funnel import PAPER_FUNNEL, Funnel
from ..model import RobotModel
from ..params import Param
from ..spec import joint, leaf, plain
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

__all__ = ["LogBLF", "LogBLFParams", "LAW"]

_CH = "choice: not in the paper; "


@dataclass(frozen=True)
class LogBLFParams(SigmaParams):
    """k1: gain of the virtual rate alpha [1/s]; k2: gain of the rate error z2 [1/s]; beta: the
    floor of kappa^2 = r^2 + beta [1/s^2]; varsigma: boundary layer of the sigma^ term [rad/s];
    plus the adaptive gains of eqs. 28-29 (Section 4's values)."""

    k1: tuple = leaf(
        joint((70.0, 50.0), "1/s", _CH + "BSMC's surface slopes c_i1, so that e' = -k1 e matches s = 0"),
        "1/s",
        check="positive",
        doc="gain of the virtual rate alpha = -(k1 + kappa) e",
    )
    k2: tuple = leaf(
        joint((70.0, 50.0), "1/s", _CH + "the rate loop as fast as the error loop (k2 = k1)"),
        "1/s",
        check="positive",
        doc="gain of -k2 z2",
    )
    beta: Param = leaf(
        Param(1.0, "1/s^2", _CH + "Tee, Ren & Ge (2011)'s kappa = sqrt((rho'/rho)^2 + beta), beta = 1"),
        "1/s^2",
        "scalar",
        "positive",
        doc="floor of kappa^2",
    )
    varsigma: tuple = leaf(
        joint(0.05, "rad/s", _CH + "SMC's boundary layer (z2, like SMC's s, is a rate)"),
        "rad/s",
        check="positive",
        doc="boundary layer of the sigma^ term",
    )


SIGNALS = ("W_norm", "sigma_hat", "e", "xi", "z2", "rho", "V", "F_hat")
_EF, _EFL, _ES, _ESL = (col(LogBLFParams, k) for k in ("eta_f", "eta_f_leak", "eta_s", "eta_s_leak"))
_QS, _DQS, _MN = (col(LogBLFParams, k) for k in ("rbf.q_scale", "rbf.dq_scale", "M_n"))
_K1, _K2, _BETA, _VS = (col(LogBLFParams, k) for k in ("k1", "k2", "beta", "varsigma"))


@step
def logblf_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Log-barrier backstepping; variant 0 = rbf (the network), 1 = exact (RNEA of the model)."""
    n = q.shape[0]
    beta = p[_BETA * n]
    for i in range(n):
        D = rho[i] * rho[i] - e[i] * e[i]
        if D <= 0.0:
            stop[0], stop[1] = i, abs(e[i]) / rho[i]
            return 1  # STEP_STOP
    if variant == 0:
        rbf_advance(st, n, t, p, _EF, _EFL, _ES, _ESL)
        rbf_estimate(st, n, q, dq, p[_QS * n], p[_DQS * n], sig, 7)
    for i in range(n):
        D = rho[i] * rho[i] - e[i] * e[i]
        rr = drho[i] / rho[i]
        dr = (ddrho[i] * rho[i] - drho[i] * drho[i]) / (rho[i] * rho[i])
        kappa = math.sqrt(rr * rr + beta)
        dkappa = rr * dr / kappa
        k1 = p[_K1 * n + i]
        alpha = -(k1 + kappa) * e[i]
        da = -dkappa * e[i] - (k1 + kappa) * de[i]
        z2 = de[i] - alpha
        sig[2, i], sig[3, i], sig[4, i], sig[5, i] = e[i], e[i] / rho[i], z2, rho[i]
        sig[6, i] = 0.5 * math.log(rho[i] * rho[i] / D) + 0.5 * z2 * z2
        if variant == 1:
            u[i] = ddqd[i] + da - p[_K2 * n + i] * z2 - e[i] / D
        else:
            vs = p[_VS * n + i]
            robust = rbf_sigma(st, n, i) * z2 / (abs(z2) + vs)
            u[i] = p[_MN * n + i] * (ddqd[i] + da - sig[7, i] - p[_K2 * n + i] * z2 - e[i] / D - robust)
            rbf_remember(st, n, t, i, z2, z2 * z2 / (abs(z2) + vs))
    if variant == 1:
        return 2  # STEP_ACCEL
    if want:
        rbf_final(st, n, sig)
    return 0  # STEP_TORQUE


class LogBLF(RBFSlidingMode):
    name = "logblf"
    variant_key = "estimate"
    variants = ("rbf", "exact")
    signal_names = SIGNALS
    law = (
        "log-barrier backstepping (Remark 1, eq. 25 with k_b = rho(t); Tee, Ren & Ge 2011): "
        "alpha = -(k1 + kappa) e, u = M_n [q_d'' + alpha' - W^T Phi - k2 z2 - e / D - sigma^ z2 / (|z2| + varsigma)]; "
        "estimate 'exact': RNEA of the known model instead of the network"
    )

    def __init__(
        self,
        robot: RobotModel,
        params: LogBLFParams = LogBLFParams(),
        estimate: str = "rbf",
        funnel: Funnel = PAPER_FUNNEL,
    ):
        self._setup(robot, params, estimate, self.variants)
        self.k1, self.k2, self.vs = (np.array(plain(x)) for x in (params.k1, params.k2, params.varsigma))
        self.beta = float(params.beta)
        self.funnel = funnel
        self.exact = estimate == "exact"
        self.signal_names = tuple(
            n for n in self.signal_names if not (self.exact and n in ("W_norm", "sigma_hat", "F_hat"))
        )


LAW = Law(
    name="logblf",
    params=LogBLFParams,
    build=lambda robot, params, variant, funnel: LogBLF(robot, params, variant, funnel),
    variant_key="estimate",
    variants=LogBLF.variants,
    signals=SIGNALS,
    signal_units=("1", "rad/s^2", "rad", "1", "rad/s", "rad", "1", "rad/s^2"),
    finals=("W_norm", "sigma_hat"),
    step=logblf_step,
    **RBF_LAW,
    start_inside=True,
    summary="log-barrier backstepping on the funnel (Remark 1, eq. 25; Tee, Ren & Ge 2011), estimate rbf / exact",
    uses_funnel=True,
)
