"""Model-based continuous finite-time terminal SMC (paper: eq. 38), a test oracle like eq. 20's.

    S = e + beta sig(e')^gamma,   1 < gamma < 2                                          (eq. 36)
    reaching law S' = -K1 S - K2 sig(S)^zeta,   0 < zeta < 1                              (eq. 37)
    u = F_u - M_i [ q_d'' + (beta gamma)^-1 sig(e')^(2 - gamma) + K1 S + K2 sig(S)^zeta ]  (eq. 38, as printed)

Reading (toolkit/PAPER.md §8, §13): with q'' = F_u + M^-1 u (eq. 5) the law whose signs realise the
reaching law is

    u_i = M_i [ -F_ui + q_di'' - (beta gamma)^-1 sig(e_i')^(2 - gamma) - K1 S_i - K2 sig(S_i)^zeta ],

i.e. the joint accelerations q_i'' = q_di'' - (beta gamma)^-1 sig(e_i')^(2 - gamma) - K1 S_i - K2 sig(S_i)^zeta.
They give S' = e' + beta gamma |e'|^(gamma-1) e'' = -beta gamma |e'|^(gamma-1) (K1 S + K2 sig(S)^zeta):
the reaching law of eq. 37 scaled by beta gamma |e'|^(gamma-1), the factor that the continuous FTSMC
drops (as eq. 39 does; keeping it makes the law singular at e' = 0). The printed form adds the
acceleration F_u to a torque and has eq. 39's printed signs; it is not implemented (eq. 39's form
``printed`` keeps those signs).

Why a law of its own rather than a form of ``ftsmc`` (eq. 39): eq. 38 has no network and no
adaptive state, and needs the exact model, while eq. 39's forms share the RBF state and W^ law. As
for eq. 20 (``known_model``), F_u contains the coupling R_i (the other joints' accelerations), so
the exact law is computed centrally: the accelerations above are turned into torques by the
controller's inverse model (Pinocchio's RNEA, or the closed form on the kernels engine). Exact for
a frictionless, undisturbed plant at the sample instants (the torque is then held). The gains are
FTSMC's (toolkit/controllers/ftsmc.py: the rule from BSMC's slopes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model import RobotModel
from ..physics import sig as sgn_pow
from ..spec import leaf, plain, to_dict
from ._ftsmc_gains import FTSMC_GAINS as _D
from .base import Law, col, step

__all__ = ["FTSMCModel", "FTSMCModelParams", "LAW"]


@dataclass(frozen=True)
class FTSMCModelParams:
    """Eq. 38's gains (FTSMC's, eqs. 36-37): beta [s^gamma rad^(1-gamma)]; gamma, zeta [1];
    K1 [1/s^2]; K2 [rad^(1-zeta)/s^2]."""

    beta: tuple = leaf(_D["beta"], "s^gamma rad^(1-gamma)", check="positive", doc="beta of eq. 36")
    gamma: tuple = leaf(_D["gamma"], "1", check="open12", doc="gamma of eq. 36, 1 < gamma < 2")
    K1: tuple = leaf(_D["K1"], "1/s^2", check="positive", doc="K1 of the reaching law eq. 37")
    K2: tuple = leaf(_D["K2"], "rad^(1-zeta)/s^2", check="positive", doc="K2 of the reaching law eq. 37")
    zeta: tuple = leaf(_D["zeta"], "1", check="open01", doc="zeta of eq. 37, 0 < zeta < 1")


SIGNALS = ("e", "s", "ddq_cmd")
UNITS = ("rad", "rad", "rad/s^2")


class FTSMCModel:
    name = "ftsmc_model"
    signal_names = SIGNALS

    def __init__(self, robot: RobotModel, params: FTSMCModelParams = FTSMCModelParams()):
        self.params = params
        gamma, zeta = np.array(plain(params.gamma)), np.array(plain(params.zeta))
        if np.any(gamma <= 1) or np.any(gamma >= 2):
            raise InputError(f"FTSMC gamma must lie in (1, 2), got {gamma.tolist()}")
        if np.any(zeta <= 0) or np.any(zeta >= 1):
            raise InputError(f"FTSMC zeta must lie in (0, 1), got {zeta.tolist()}")

    def describe(self) -> dict:
        return {
            "name": self.name,
            "law": "eq. 38 with the exact model, signs consistent with eq. 5 (computed-torque form)",
            "parameters": to_dict(self.params),
        }


_BE, _GA, _K1, _K2, _ZE = (col(FTSMCModelParams, k) for k in ("beta", "gamma", "K1", "K2", "zeta"))


@step
def ftsmc_model_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Eq. 38 in computed-torque form: the accelerations through the controller's inverse model."""
    n = q.shape[0]
    for i in range(n):
        be, ga = p[_BE * n + i], p[_GA * n + i]
        S = e[i] + be * sgn_pow(de[i], ga)
        a = (
            ddqd[i]
            - sgn_pow(de[i], 2.0 - ga) / (be * ga)
            - p[_K1 * n + i] * S
            - p[_K2 * n + i] * sgn_pow(S, p[_ZE * n + i])
        )
        u[i] = a
        sig[0, i], sig[1, i], sig[2, i] = e[i], S, a
    return 2  # STEP_ACCEL


LAW = Law(
    name="ftsmc_model",
    params=FTSMCModelParams,
    build=lambda robot, params, variant, funnel: FTSMCModel(robot, params),
    signals=SIGNALS,
    signal_units=UNITS,
    step=ftsmc_model_step,
    summary="eq. 38, the model-based continuous FTSMC, with the exact model (an oracle: exact without friction)",
)
